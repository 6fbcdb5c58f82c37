"""How ``duallqr`` explains itself: the rule for stdout and stderr, shown by ``duallqr
--help`` and written out in docs/cli.md."""

from __future__ import annotations

__all__ = ["OUTPUT", "OUTPUT_RULES"]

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
