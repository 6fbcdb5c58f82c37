"""Upper bounds on every size a user can set, checked before any work starts.

Each bound is far above what the paper's protocol needs (the value in brackets) and
low enough that a mistyped option fails at once with one line instead of filling the
memory or running for days (docs/reliability.md, class "Unbounded sizes"). Pure data:
no imports, so every layer may use it.
"""

__all__ = [
    "MAX_GRID_VALUES",
    "MIN_RHO_STEP",
    "MAX_TRIALS",
    "MAX_DEMOS",
    "MAX_DEMO_RATE_HZ",
    "MAX_GENERATED_SAMPLES",
    "MIN_MODEL_RATE_HZ",
    "MAX_MODEL_RATE_HZ",
    "MAX_MODEL_STEPS",
    "MAX_TASK_DURATION_S",
    "MAX_CONTROL_RATE_HZ",
    "MAX_LOG_RATE_HZ",
    "MAX_IK_RATE_HZ",
    "MAX_CONTROL_STEPS",
    "MIN_PLANT_TIME_STEP_S",
    "MIN_LATENCY_PERIOD_S",
    "MAX_MODEL_ARRAY_BYTES",
    "MAX_REG_COVAR",
    "MAX_SEED",
    "MAX_EXTRA_FRAMES",
    "MAX_ANGLE_RAD",
    "MAX_TRAINING_POINTS",
    "MAX_POSE_LOG_ROWS",
    "MAX_POSE_LOG_REACH_M",
    "MAX_MOCAP_LATENCY_S",
    "MAX_WORKSPACE_MARGIN_M",
    "MAX_POSE_AGE_S",
    "MAX_STALE_S",
]

#: Values in one list or grid of a command line (rho values, goals ...) [21 rhos].
MAX_GRID_VALUES = 1000
#: Smallest step of a ``start:stop:step`` rho grid; grid values are kept to 1e-6 [0.3].
MIN_RHO_STEP = 1e-6
#: Trials per control cost of the grasp experiment [10].
MAX_TRIALS = 1000
#: Demonstrations ``duallqr demos --n`` generates, and a demonstration file may hold [40].
MAX_DEMOS = 10_000
#: Points EM fits: demonstrations x samples, x demonstrations again under the authors'
#: cross pairing [40 x 96 = 3,840; cross 153,600].
MAX_TRAINING_POINTS = 1_000_000
#: Recording rate of generated demonstrations, and the rate bags are resampled at [20 Hz].
MAX_DEMO_RATE_HZ = 10_000.0
#: Samples ``duallqr demos`` generates in all, demonstrations x ~17 s x rate [14,000].
MAX_GENERATED_SAMPLES = 10_000_000
#: Model steps per second at execution (``train --rate``, a model's ``rate_hz``) [6 Hz].
MIN_MODEL_RATE_HZ = 0.1
MAX_MODEL_RATE_HZ = 1000.0
#: Length of a model's time axis (``train --samples``) [96].
MAX_MODEL_STEPS = 10_000
#: A model's task duration, steps / rate [16 s].
MAX_TASK_DURATION_S = 600.0
#: Scenario rates: controller, pose log, differential IK [6, 30, 6 Hz; grasp 120 Hz].
MAX_CONTROL_RATE_HZ = 1000.0
MAX_LOG_RATE_HZ = 1000.0
MAX_IK_RATE_HZ = 2000.0
#: Control steps of one run, duration x control rate (the gains are precomputed) [96].
MAX_CONTROL_STEPS = 100_000
#: Time step of the servo arm's plant, ``plant_config.time_step`` [1/1200 s].
MIN_PLANT_TIME_STEP_S = 1e-5
#: Sampling period of the target latency's delay line (1 s of delay = 10,000 steps) [1/1200 s].
MIN_LATENCY_PERIOD_S = 1e-4
#: Decompressed size of one array of a model file [the shipped model's largest: 8 kB].
MAX_MODEL_ARRAY_BYTES = 64 << 20
#: Covariance regularisation of ``train --reg``: at most (0.1 m)^2 added to each variance [1e-8].
MAX_REG_COVAR = 1e-2
#: Random seeds (numpy and scikit-learn take 0 .. 2**32 - 1) [0].
MAX_SEED = 2**32 - 1
#: Task frames beyond the start and end frames (``--via-frame``, ``extra_frames``) [0].
MAX_EXTRA_FRAMES = 8
#: Largest |roll|, |pitch|, |yaw| of a demonstration (2 pi: angles in degrees are refused).
MAX_ANGLE_RAD = 6.283185307179586
#: Rows of a replayed pose log (``execute --apple replay:FILE``) [30 s at 120 Hz = 3,600].
MAX_POSE_LOG_ROWS = 10_000_000
#: Largest distance of a replayed apple from the robot's base: twice the UR5e's reach of
#: 0.85 m, so a log in millimetres (or centimetres) is refused [0.5-0.9 m].
MAX_POSE_LOG_REACH_M = 2.0
#: execute's safety settings: beyond these a watchdog or a box no longer guards anything.
#: Motion-capture latency added to each pose's age [Motive: 0.011 s].
MAX_MOCAP_LATENCY_S = 1.0
#: Workspace box margin around the start pose and the first apple pose; more than the
#: UR5e's 0.85 m reach bounds nothing [0.25 m].
MAX_WORKSPACE_MARGIN_M = 1.0
#: Apple pose age under which the arm moves [0.1 s], and stale time before the stop [1 s].
MAX_POSE_AGE_S = 1.0
MAX_STALE_S = 10.0
