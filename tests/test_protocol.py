"""The paper's protocol (docs/protocol.md), checked once, here, against the source.

Every other module imports these values from drake_duallqr.protocol; what is checked
here is the transcription and the relations the paper states between the numbers."""

import numpy as np

from drake_duallqr import protocol as P


def test_factorial_has_the_papers_13167_runs():
    oscillations = 1 + len(P.OSCILLATION_AXES) * len(P.OSCILLATION_LEVELS)  # none + 6 x 3
    assert len(P.RHOS) * oscillations * len(P.GOALS) * len(P.CONTROLLERS) == 13_167


def test_rho_grid_is_minus_three_to_three_in_steps_of_0_3():
    r = np.array(P.RHOS)
    assert r[0] == -3.0 and r[-1] == 3.0 and 0.0 in P.RHOS
    np.testing.assert_allclose(np.diff(r), 0.3, atol=1e-12)
    assert set(P.GRASP_RHOS) <= set(P.RHOS) and max(P.GRASP_RHOS) == 0.0 and len(P.GRASP_RHOS) * 10 == 110


def test_goals_change_one_value_of_the_central_goal():
    deltas = {"x": (0, 0.1), "y": (1, 0.2), "z": (2, 0.05), "roll": (3, 0.2), "yaw": (5, 0.2)}
    np.testing.assert_array_equal(P.GOALS["central"], [0.2171, 0.2657, -0.2621, 0.0047, 0.0069, 1.4632])
    for name, g in P.GOALS.items():
        if name == "central":
            continue
        i, d = deltas[name[:-1]]
        diff = g - P.CENTRAL_GOAL
        expected = np.zeros(6)
        expected[i] = d if name.endswith("+") else -d
        np.testing.assert_allclose(diff, expected, atol=1e-12)
    assert len({tuple(g) for g in P.GOALS.values()}) == 11
    assert not P.GOALS["x+"].flags.writeable  # nobody can move a goal by accident


def test_amplitudes_grow_with_the_level_and_axes_index_pose_vectors():
    pos = [P.AMPLITUDES[lv][0] for lv in P.AMPLITUDE_LEVELS]
    rot = [P.AMPLITUDES[lv][1] for lv in P.AMPLITUDE_LEVELS]
    assert pos == sorted(pos) and rot == sorted(rot) and pos[0] == rot[0] == 0.0
    assert P.AMPLITUDES["high"] == (0.15, 0.45) and P.FREQUENCY == 1.0
    assert [P.AXIS_INDEX[a] for a in P.OSCILLATION_AXES] == list(range(6)) and P.AXIS_INDEX["none"] == -1


def test_limits_and_threshold():
    assert P.LIMITS == {"x": 0.03, "z": 0.10, "roll": 0.07, "pitch": 0.07, "yaw": 0.07}
    assert "y" not in P.LIMITS  # y is the approach axis: it selects the final approach
    assert P.APPROACH_Y_M == 0.05 and P.REQUIRED_ACCURACY == 0.88


def test_protocol_imports_no_drake():
    import subprocess
    import sys

    code = "import sys, drake_duallqr.protocol; sys.exit('pydrake' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
