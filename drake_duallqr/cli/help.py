"""How ``duallqr`` explains itself: the help's layout, each command's description and
examples, and the two groups of commands in ``duallqr --help``.

Everything listed is generated from the parsers (the commands' one-line helps, the
options of each command), so the overview cannot drift from what the parser accepts;
tests/test_cli_help.py parses every example shown.
"""

from __future__ import annotations

import argparse
import re
import textwrap

__all__ = [
    "HelpFormatter",
    "add_command",
    "example_commands",
    "group_commands",
    "OUTPUT",
    "OUTPUT_RULES",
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
- **stderr carries everything else**: progress (`sweep: 12/54 runs, ...`), notes (`wrote
  model.npz: ...`, `wrote replay.html`, the Meshcat URL, `duallqr sweep: note: ...`, all
  that `duallqr emulate` says while serving), warnings (`duallqr COMMAND: warning: ...`),
  and on a failure exactly one error line (`duallqr COMMAND: error: ...`).
- **`--quiet`** (every command) silences the progress and the notes. It never changes
  stdout, and warnings and errors still show.
- **`--verbose`** (every command) keeps Drake's log lines and numpy's warnings on stderr,
  which are otherwise dropped."""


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
