"""The flags that set a scenario field, each as the YAML it stands for.

One override language (Drake's ``examples/hardware_sim``): YAML written over the preset
with :meth:`~drake_duallqr.scenario.Scenario.with_yaml`. A scenario is the preset, then
``--config FILE``, then ``--scenario-text YAML``, then each flag of :data:`SCENARIO_FLAGS`
given, in the table's order (a flag is the most specific; docs/cli.md). Each flag's
value becomes a Python value written as YAML by
:func:`~drake_duallqr.scenario.yaml_text.yaml_text`; a flag that cannot apply (``--predict``
without a latency) or a bad value is one error line naming the flag.
"""

from __future__ import annotations

from drake_duallqr.scenario.yaml_text import yaml_text

__all__ = ["SCENARIO_FLAGS", "flag_yaml", "apply_flags"]


def _divides(period: float, delay: float) -> bool:
    n = round(delay / period)
    return n >= 1 and abs(n * period - delay) <= 1e-9 * delay


def _latency(delay: float, scenario) -> dict:
    """0 for none; else the delay, sampled at the scenario's period when that divides it,
    else at :class:`~drake_duallqr.scenario.Latency`'s default (1/1200 s): 45 ms on the
    grasp preset's 240 Hz frames."""
    from drake_duallqr.scenario import Latency

    if delay == 0.0:
        return {"latency": None}
    if scenario.latency is not None and _divides(scenario.latency.period_s, delay):
        return {"latency": {"delay_s": delay}}
    return {"latency": {"delay_s": delay, "period_s": Latency.period_s}}


def _conventions(name: str, scenario) -> dict:
    from drake_duallqr.conventions import named

    return {"conventions": named(name)}


def _switches(assignments: list, scenario) -> dict:
    from drake_duallqr.conventions import PAPER

    c = PAPER.with_assignments(assignments)  # each NAME=VALUE parsed to its switch's type
    return {"conventions": {a.partition("=")[0]: getattr(c, a.partition("=")[0]) for a in assignments}}


#: ``(flag, value -> YAML)``: what a flag given on the command line writes over the
#: scenario, in the order applied; the argparse name is the flag's (``--extra-frame``:
#: ``args.extra_frame``). A flag not given (None, False, []) writes nothing. The function
#: takes the value and the scenario it is written over.
SCENARIO_FLAGS = (
    ("--controller", lambda v, s: {"controller": v}),
    ("--rho", lambda v, s: {"rho": v}),
    ("--model", lambda v, s: {"model": str(v)}),
    ("--latency", _latency),
    ("--predict", lambda v, s: {"predictor": {}}),
    ("--extra-frame", lambda v, s: {"extra_frames": v}),
    ("--conventions", _conventions),
    ("--convention", _switches),
    ("--start-q", lambda v, s: {"start_q": v}),  # your own cell
    ("--base-pose", lambda v, s: {"base_pose": v}),
)


def flag_yaml(flag: str, value, scenario) -> str:
    """The YAML ``flag`` with ``value`` writes over ``scenario``."""
    fragment = dict(SCENARIO_FLAGS)[flag]
    return yaml_text(fragment(value, scenario))


def apply_flags(args, scenario):
    """``scenario`` with every scenario flag given in ``args`` written over it, in the
    order of :data:`SCENARIO_FLAGS`; a refused value is a ValueError naming the flag."""
    for flag, _ in SCENARIO_FLAGS:
        value = getattr(args, flag[2:].replace("-", "_"), None)
        if value is None or value is False or (isinstance(value, list) and not value):
            continue
        scenario = scenario.with_yaml(flag_yaml(flag, value, scenario), flag)
    return scenario
