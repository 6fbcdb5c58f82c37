"""How ``duallqr`` explains itself: the help's layout, each command's description and
examples, the two groups of commands in ``duallqr --help``, and the suggestion for a
mistyped command or option.

Everything listed is generated from the parsers (the commands' one-line helps, the
options of each command), so the overview cannot drift from what the parser accepts;
tests/test_cli_help.py parses every example shown.
"""

from __future__ import annotations

import argparse
import difflib
import re
import textwrap

__all__ = [
    "HelpFormatter",
    "add_command",
    "example_commands",
    "group_commands",
    "unknown_command",
    "unrecognized",
    "OUTPUT",
    "OUTPUT_RULES",
    "OVERRIDE_RULES",
]

#: The rule for stdout and stderr, shown by ``duallqr --help`` (docs/cli.md says more).
OUTPUT = """output:
  stdout  the results: tables, metrics, and with --json exactly one JSON document
  stderr  progress, notes (wrote ...), warnings, and on a failure one error line;
          --quiet silences the progress and the notes, never the results or a warning"""


#: docs/cli.md's section on what goes where, after the overview (:func:`.parser.cli_reference`).
OUTPUT_RULES = """## Output, quiet, and usage errors

One rule for every command:

- **stdout carries the results**: the tables, metrics and statistics a command prints,
  the lines you pipe or redirect. With `--json` it carries exactly one JSON document and
  nothing else (`duallqr demos --json | python -m json.tool` works), on every command that
  has `--json`; infinities and NaN are written as `null`.
- **stderr carries everything else**: progress (`sweep: 12/54 runs, ...`; on a terminal,
  `duallqr execute` redraws one line while the run goes: elapsed seconds, ticks, missed
  periods, state), notes (`wrote model.npz: ...`, `wrote replay.html`, the Meshcat URL,
  `duallqr sweep: note: ...`, all that `duallqr emulate` says while serving), warnings
  (`duallqr COMMAND: warning: ...`), and on a failure exactly one error line (`duallqr
  COMMAND: error: ...`).
- **`--quiet`** (every command) silences the progress and the notes. It never changes
  stdout, and warnings and errors still show.
- **`--verbose`** (every command) keeps Drake's log lines and numpy's warnings on stderr,
  which are otherwise dropped.

`duallqr` with no command prints the overview above (what `duallqr --help` prints) on
stdout, one line on stderr (`duallqr: error: a command is needed (duallqr --help lists
them)`) and exits with status 2, a usage error: `duallqr | less` shows the overview, and
a script that lost its command fails.

A mistyped command or option is a usage error (status 2) with the closest name, when one
is close: `duallqr simulte` says `duallqr: error: unknown command 'simulte' (did you mean
'simulate'?)`, and `duallqr simulate --contoller inf` says `duallqr simulate: error:
unrecognized arguments: --contoller inf (did you mean --controller?)`. An unambiguous
prefix of an option is that option (`--contr inf`)."""

#: docs/cli.md's section on the scenario's one override language (:func:`.parser.cli_reference`).
OVERRIDE_RULES = """## Scenario overrides: one language

A scenario is YAML written over a preset, as in Drake's `examples/hardware_sim`: the same
fields and variant tags as a scenario file (docs/architecture.md, "The scenario"). `simulate`
builds it in this order, each step written over the one before:

1. `--preset NAME` (default paper), or `--config FILE`, which names its own preset;
2. `--scenario-text YAML`;
3. each scenario flag given, which stands for a YAML fragment (the table
   `SCENARIO_FLAGS` in `drake_duallqr/cli/scenario_flags.py`): `--controller inf` is
   `{controller: inf}`, `--rho 0.3` `{rho: 0.3}`, `--model FILE` `{model: "FILE"}`,
   `--latency 0.045` `{latency: {delay_s: 0.045}}` (sampled at the scenario's period when
   that divides it, else at 1/1200 s; `--latency 0` is `{latency: null}`), `--predict`
   `{predictor: {}}`, `--extra-frame POSE` `{extra_frames: [POSE, ...]}`, `--conventions
   NAME` every switch of that set and `--convention NAME=VALUE` `{conventions: {NAME: VALUE}}`.

A flag comes last because it is the most specific: with

```
duallqr simulate --preset grasp --scenario-text '{rho: 0.3, arm: !ServoArm {servoj: null}}' --rho -0.6
```

the run has rho -0.6, the grasp preset's arm without its servoJ filter, and everything
else the grasp preset's. A value a field refuses, or a flag that does not apply to the
scenario (`--predict` with no latency), is one error line naming the flag or
`--scenario-text`, e.g. `duallqr simulate: error: --predict: the predictor needs a latency
to compensate (set latency, or predictor: null)`. `execute` writes its `--controller`,
`--rho` and `--model` the same way over the hardware scenario (the grasp preset without
simulated latency, commands held at once)."""


class HelpFormatter(argparse.HelpFormatter):
    """Prose paragraphs wrapped to the terminal's width; a block kept as written: a
    paragraph whose first line ends with ':' and whose other lines are indented (an
    ``examples:`` or ``exit status:`` list), or one that starts indented."""

    def _fill_text(self, text, width, indent):
        out = []
        for para in textwrap.dedent(text).strip("\n").split("\n\n"):
            lines = para.splitlines()
            block = para.startswith(" ") or (
                len(lines) > 1 and lines[0].endswith(":") and all(line.startswith(" ") for line in lines[1:])
            )
            if block:
                out.append("\n".join(indent + line for line in lines))
            else:
                out.append(
                    textwrap.fill(" ".join(para.split()), width, initial_indent=indent, subsequent_indent=indent)
                )
        return "\n\n".join(out)


def _examples(text: str) -> str:
    """``examples:`` and the lines of ``text`` (``# what it does`` above each command), indented."""
    return "examples:\n" + textwrap.indent(textwrap.dedent(text).strip("\n"), "  ")


def add_command(sub, name: str, common, *, help: str, description: str, examples: str, **kw):
    """``sub.add_parser(name)`` with ``common``'s options (--verbose, --quiet), the one-line
    ``help`` of the overview, the ``description`` of ``duallqr NAME --help`` and its
    ``examples`` (commands that work, each under a ``# comment``)."""
    return sub.add_parser(
        name,
        parents=[common],
        help=help,
        description=description,
        epilog=_examples(examples),
        formatter_class=HelpFormatter,
        **kw,
    )


def example_commands(parser: argparse.ArgumentParser) -> list[str]:
    """The ``duallqr ...`` command lines of ``parser``'s help (its examples), without a
    pipe's second half or a ``&&``'s."""
    out = []
    for line in (parser.epilog or "").splitlines():
        line = line.strip()
        if line.startswith("duallqr "):
            out += [part.strip() for part in re.split(r"&&", line.split(" | ")[0]) if part.strip()]
    return out


def group_commands(parser: argparse.ArgumentParser, sub, groups) -> None:
    """List ``sub``'s commands in ``parser``'s help under a heading per group (``groups``:
    ``(title, names)`` pairs, every command in one), before the options, in place of
    argparse's single ``positional arguments`` block. Each line is the command's own
    one-line help (argparse's entry for it), so the listing follows the parsers."""
    entries = {a.dest: a for a in sub._choices_actions}  # argparse's line per command
    listed = [n for _, names in groups for n in names]
    if sorted(listed) != sorted(entries):
        raise AssertionError(f"every command in exactly one group: {sorted(listed)} != {sorted(entries)}")
    made = []
    for title, names in groups:
        group = parser.add_argument_group(title)
        group._group_actions.extend(entries[n] for n in names)
        made.append(group)
    parser._positionals._group_actions.remove(sub)  # its block would list them all again
    parser._action_groups = made + [g for g in parser._action_groups if g not in made]


def _did_you_mean(word: str, choices) -> str | None:
    """The choice closest to ``word``, if close enough; options compared without their
    leading dashes, which every one shares."""
    names = {c.lstrip("-"): c for c in choices}
    match = difflib.get_close_matches(word.lstrip("-"), list(names), n=1, cutoff=0.6)
    return names[match[0]] if match else None


def unknown_command(word: str, choices) -> str:
    """The one line for a command that is not one, with the closest command if any."""
    close = _did_you_mean(word, choices)
    if close:
        return f"unknown command {word!r} (did you mean {close!r}?)"
    return f"unknown command {word!r} (the commands: {', '.join(choices)}; see duallqr --help)"


def unrecognized(extras: list[str], parser: argparse.ArgumentParser) -> str:
    """argparse's 'unrecognized arguments' line for ``parser`` (a command), with the
    closest option of that command for each mistyped one."""
    options = [s for a in parser._actions for s in a.option_strings if s.startswith("--")]
    close = []
    for word in extras:
        if word.startswith("--"):
            match = _did_you_mean(word.split("=", 1)[0], options)
            if match and match not in close:
                close.append(match)
    line = f"unrecognized arguments: {' '.join(extras)}"
    if close:
        return line + f" (did you mean {' or '.join(close)}?)"
    return line + f" (see {parser.prog} --help)"
