# The paper preset run the way the authors' code ran it (docs/protocol.md, "What the
# authors' code does differently"): every switch of drake_duallqr.conventions at
# the authors' value, everything else the paper preset's. With no model file, runs use
# the shipped model trained under these conventions (drake_duallqr/data/model_authors.npz).
preset: authors
arm: !KinematicArm {}
target: !Sinusoid {}
latency: null
predictor: null
conventions:
  frame_transform: mirrored
  dual_end_state: moving_frame
  gmr_covariance: moment_matched
  em_init: random
  n_components: 5
  pairing: cross
  time_index: authors
  phase: random
  ik: position
  inf_frame: start
