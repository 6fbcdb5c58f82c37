#!/usr/bin/env bash
# Reproduce every number of docs/reproduction.md on this machine (2 cores: a few hours).
#   bash experiments/reproduce.sh [RESULTS_DIR]
set -euo pipefail
out="${1:-results}"
duallqr sweep --preset paper --out "$out/paper"            # 13,167 runs, resumable
# Reports go under "_" names inside the results: Parquet readers skip them, so
# pandas.read_parquet("$out/paper") still reads the runs after the report.
duallqr report "$out/paper"                                  # -> $out/paper/_report: Table 1, figure, claims (paper's angle formula)
duallqr report "$out/paper" --out "$out/paper/_report_chord" --rotation rotation_chord  # the authors' chord variant
duallqr sweep --preset paper --conventions authors --out "$out/authors"   # the same 13,167 runs under the authors' conventions
duallqr report "$out/authors"                                # -> $out/authors/_report: claims (a)-(e) under the authors' conventions
duallqr attribution "$out/attribution" --paper "$out/paper" --authors "$out/authors"  # each switch both ways (25 variants x 627 runs) + Table 1 in four columns
# The authors' EM starts at random: the two sets and the authors' two training-switch
# removals that move the gap most, with every model retrained at EM seeds 0-4.
duallqr attribution "$out/em_seeds" --em-seeds 0:4 --variant paper --variant authors \
    --variant "authors - frame_transform (=proper)" --variant "authors - n_components (=6)"
duallqr grasp --out "$out/grasp"                            # 110 apple-grasping trials
duallqr ablation "$out/ablation"                          # latency / compute delay / arm dynamics
duallqr beyond "$out/beyond"                              # latency compensation (docs/beyond.md)
duallqr sensitivity "$out/sensitivity"                    # claim (a) against the demonstrations' statistics (a sensitivity)
