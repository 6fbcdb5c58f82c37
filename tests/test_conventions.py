"""Conventions as data: the record, its named sets, its place in the Scenario and YAML."""

import dataclasses

import pytest

from drake_duallqr import conventions as C
from drake_duallqr.conventions import AUTHORS, PAPER, SWITCHES, Conventions, as_conventions, named, shipped_model_path
from drake_duallqr.scenario import Scenario, preset


def _load(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return Scenario.from_yaml(p)


def test_every_switch_defaults_to_the_paper_and_authors_sets_every_one():
    assert Conventions() == PAPER and [f.name for f in dataclasses.fields(Conventions)] == list(SWITCHES)
    for name, (paper, authors) in SWITCHES.items():
        assert getattr(PAPER, name) == paper and getattr(AUTHORS, name) == authors
    assert PAPER.differences() == {} and set(AUTHORS.differences()) == set(SWITCHES)
    assert set(C.TRAINING) | set(C.RUN_TIME) == set(SWITCHES) and set(C.TRAINING) & set(C.RUN_TIME) == {
        "frame_transform"
    }


def test_the_values_are_the_kernels_own():
    from drake_duallqr.control.timing import PHASE_RULES, TIME_INDEX_RULES
    from drake_duallqr.learning.demos import PAIRINGS
    from drake_duallqr.learning.gaussians import GMR_COVARIANCES
    from drake_duallqr.learning.tpgmm import AUTHORS_FIT_OPTIONS, EM_INITS
    from drake_duallqr.poses import FRAME_TRANSFORMS
    from drake_duallqr.scenes.ur5e import IK_MODES
    from drake_duallqr.systems.inf_lqr import INF_FRAMES

    assert SWITCHES["frame_transform"] == FRAME_TRANSFORMS and SWITCHES["gmr_covariance"] == GMR_COVARIANCES
    assert SWITCHES["em_init"] == EM_INITS and SWITCHES["pairing"] == PAIRINGS and SWITCHES["phase"] == PHASE_RULES
    assert SWITCHES["inf_frame"] == INF_FRAMES
    assert SWITCHES["ik"] == IK_MODES and [
        Conventions(time_index=v).time_index_rule for v in SWITCHES["time_index"]
    ] == list(TIME_INDEX_RULES)
    # Training the authors' way is AUTHORS_FIT_OPTIONS, the record's switches and pbdlib's EM limits.
    assert AUTHORS.fit_options() == AUTHORS_FIT_OPTIONS
    assert PAPER.fit_options() == {
        "n_components": 6,
        "frame_transform": "proper",
        "init": "kbins",
        "pairing": "matched",
    }


def test_each_training_switch_changes_its_fit_option_only():
    base = PAPER.fit_options()
    option = {
        "frame_transform": "frame_transform",
        "em_init": "init",
        "n_components": "n_components",
        "pairing": "pairing",
    }
    for name in C.TRAINING:
        opts = PAPER.with_assignments([(name, SWITCHES[name][1])]).fit_options()
        changed = {k for k in set(opts) | set(base) if opts.get(k) != base.get(k)}
        assert changed == {option[name]} | ({"max_iter", "tol"} if name == "em_init" else set())
        assert PAPER.with_assignments([(name, SWITCHES[name][1])]).training_label == "custom"
    for name in set(C.RUN_TIME) - set(C.TRAINING):  # run-time switches do not touch training
        assert PAPER.with_assignments([(name, SWITCHES[name][1])]).fit_options() == base


def test_labels_and_keys_name_the_set_or_its_differences():
    assert (PAPER.label, PAPER.key, AUTHORS.label, AUTHORS.key) == ("paper", "", "authors", "authors")
    one = PAPER.with_assignments(["gmr_covariance=moment_matched"])
    assert (one.label, one.key) == ("custom", "paper+gmr_covariance=moment_matched")
    minus = AUTHORS.with_assignments(["em_init=kbins", "n_components=6"])
    assert (minus.label, minus.key) == ("custom", "authors+em_init=kbins,n_components=6")
    keys = {PAPER.with_assignments([f"{n}={v[1]}"]).key for n, v in SWITCHES.items()} | {
        AUTHORS.with_assignments([f"{n}={v[0]}"]).key for n, v in SWITCHES.items()
    }
    assert len(keys) == 2 * len(SWITCHES)  # every single-switch ablation has its own key


@pytest.mark.parametrize(
    "assignment, match",
    [
        (
            "frame_transform=sideways",
            "unknown value 'sideways' for convention frame_transform \\(expected proper or mirrored\\)",
        ),
        ("colour=red", "unknown convention 'colour' \\(expected one of frame_transform, "),
        ("ik", "a convention is NAME=VALUE, got 'ik'"),
        ("n_components=five", "convention n_components must be a positive integer, got 'five'"),
        ("n_components=0", "convention n_components must be a positive integer, got 0"),
    ],
)
def test_a_bad_assignment_is_one_line_naming_it(assignment, match):
    with pytest.raises(ValueError, match=match) as info:
        PAPER.with_assignments([assignment])
    assert "\n" not in str(info.value)


def test_assignments_and_named_sets():
    c = PAPER.with_assignments(["n_components = 5", ("ik", "position")])
    assert (c.n_components, c.ik) == (5, "position") and PAPER.n_components == 6  # copies
    assert named("authors") == AUTHORS and named("authors") is not AUTHORS
    with pytest.raises(ValueError, match="unknown conventions 'pbdlib' \\(expected paper or authors\\)"):
        named("pbdlib")
    assert as_conventions("authors") == AUTHORS and as_conventions({"phase": "random"}).phase == "random"
    assert as_conventions(["phase=random"], AUTHORS) == AUTHORS and as_conventions(AUTHORS) is not AUTHORS


def test_shipped_models_by_training_switches():
    assert shipped_model_path(PAPER).name == "model.npz" and shipped_model_path(AUTHORS).name == "model_authors.npz"
    # The run-time switches do not choose the model.
    assert shipped_model_path(AUTHORS.with_assignments(["ik=differential", "phase=zero"])).name == "model_authors.npz"
    with pytest.raises(
        ValueError,
        match="no shipped model was trained with frame_transform=mirrored, em_init=kbins, n_components=6, pairing=matched",
    ):
        shipped_model_path(PAPER.with_assignments(["frame_transform=mirrored"]))


def test_a_model_of_another_frame_transform_is_refused_and_training_switches_come_from_the_model():
    from drake_duallqr.learning.tpgmm import load_model

    paper, authors = load_model(shipped_model_path(PAPER)), load_model(shipped_model_path(AUTHORS))
    assert (
        Conventions.model_record(authors) == AUTHORS.training() and Conventions.model_record(paper) == PAPER.training()
    )
    with pytest.raises(
        ValueError,
        match="^model m.npz was trained with frame_transform=proper, but the run's conventions say frame_transform=mirrored",
    ) as info:
        AUTHORS.check_model(paper, "model m.npz")
    assert "\n" not in str(info.value)
    assert PAPER.effective(paper) == PAPER and AUTHORS.effective(authors) == AUTHORS
    mixed = AUTHORS.with_assignments(["frame_transform=proper"]).effective(paper)
    assert mixed.training() == PAPER.training() and mixed.ik == "position" and mixed.label == "custom"


# ---------------------------------------------------------------------- in the Scenario
def test_the_authors_preset_is_the_paper_preset_with_every_switch_the_authors():
    a, p = preset("authors"), preset("paper")
    assert a.conventions == AUTHORS and p.conventions == PAPER
    assert dataclasses.replace(a, preset="paper", conventions=PAPER) == p


def test_overrides_take_a_named_set_a_mapping_or_assignments():
    assert preset("paper", conventions="authors").conventions == AUTHORS
    assert preset("authors", conventions={"em_init": "kbins"}).conventions == dataclasses.replace(
        AUTHORS, em_init="kbins"
    )
    assert preset("authors", conventions=["ik=differential"]).conventions.ik == "differential"
    with pytest.raises(ValueError, match="unknown value 'x' for convention ik"):
        preset("paper", conventions={"ik": "x"})
    with pytest.raises(ValueError, match="moving-frame DualLQR .* takes no extra frames"):
        preset("paper", conventions=["dual_end_state=moving_frame"], extra_frames=[[0.1, 0, 0, 0, 0, 0]])


def test_yaml_sets_switches_on_top_of_the_preset(tmp_path):
    s = _load(tmp_path, "preset: authors\nconventions: {em_init: kbins, n_components: 6}\n")
    assert s.conventions == dataclasses.replace(AUTHORS, em_init="kbins", n_components=6)
    assert _load(tmp_path, "conventions:\n  gmr_covariance: moment_matched\n").conventions == PAPER.with_assignments(
        ["gmr_covariance=moment_matched"]
    )
    assert Scenario.from_yaml(_write(tmp_path, preset("authors").to_yaml())) == preset("authors")
    for text, match in (
        ("conventions: {phase: sometimes}\n", "s.yaml: unknown value 'sometimes' for convention phase"),
        ("conventions: {phases: random}\n", "s.yaml: .*'phases'.* unknown"),
    ):
        with pytest.raises(ValueError, match=match) as info:
            _load(tmp_path, text)
        assert "\n" not in str(info.value)


def _write(tmp_path, text):
    p = tmp_path / "round_trip.yaml"
    p.write_text(text)
    return p
