"""The command line's parser: ``duallqr`` itself and its exit statuses.

Each group of commands adds its own parsers: :mod:`drake_duallqr.cli.core_parsers`
(demos, train, show, simulate), :mod:`drake_duallqr.cli.robot_parsers` (execute,
emulate) and :mod:`drake_duallqr.cli.experiment_parsers` (sweep, grasp, ablation,
beyond, sensitivity, attribution, report); their option value types, and the options
several commands share, are in :mod:`drake_duallqr.cli.options`; the help's layout (the
two groups of commands, each command's description and examples) and the suggestion for
a mistyped command or option are :mod:`drake_duallqr.cli.help`'s.
"""

from __future__ import annotations

import argparse
import sys

from drake_duallqr.cli.app import add_app_parser
from drake_duallqr.cli.core_parsers import add_core_parsers
from drake_duallqr.cli.experiment_parsers import add_experiment_parsers
from drake_duallqr.cli.help import (
    OUTPUT,
    OUTPUT_RULES,
    OVERRIDE_RULES,
    HelpFormatter,
    group_commands,
    unknown_command,
    unrecognized,
)
from drake_duallqr.cli.robot_parsers import add_robot_parsers

__all__ = ["build_parser", "cli_reference"]


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage block), exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _Duallqr(_Parser):
    """``duallqr`` itself: no command prints the overview; a mistyped command or option
    gets the closest one as a suggestion. Each is a usage error: exit status 2."""

    def parse_args(self, args=None, namespace=None):
        args = list(sys.argv[1:] if args is None else args)
        commands = self._commands.choices
        word = next((a for a in args if not a.startswith("-")), None)
        asked = {"-h", "--help", "--version"} & set(args[: args.index(word) if word else len(args)])
        if word is None and not asked:  # `duallqr`, or `duallqr --verbose`: what --help prints, on stdout
            self.print_help(sys.stdout)
            sys.stdout.flush()
            self.exit(2, f"{self.prog}: error: a command is needed ({self.prog} --help lists them)\n")
        if word is not None and word not in commands and not asked:
            self.exit(2, f"{self.prog}: error: {unknown_command(word, commands)}\n")
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:  # said by the command whose options these are not
            command = commands[parsed.command]
            command.exit(2, f"{command.prog}: error: {unrecognized(extras, command)}\n")
        return parsed


#: The exit statuses of every command (cli/entry.py), shown by ``duallqr --help``.
EXIT_STATUSES = """exit status:
  0    done
  1    refused (a bad input, a failed check, the environment), or a robot run's fault
       whose stop was seen (one line on stderr says which)
  2    a usage error (argparse), or no command (the overview on stdout)
  3    a run that ran but did not end ok: ik_stuck, target_nan, nan; late (a robot
       loop that missed over 1 % of its periods)
  4    a robot run whose stop was NOT confirmed: the arm was not seen at rest
  70   a bug (internal error; DUALLQR_DEBUG=1 shows the traceback)
  130  interrupted by Ctrl-C (SIGINT); 143 by SIGTERM; 129 by SIGHUP (each handled as
       Ctrl-C: the robot stopped, what was done kept, one line)
  141  the reader of stdout went away (| head)"""


#: What ``duallqr --help`` shows first, after the commands: a first session.
FIRST_SESSION = """a first session:
  # the shipped demonstrations, in numbers
  duallqr demos --stats
  # fit a model to them (a minute), then look at it
  duallqr train --out model.npz && duallqr show model.npz
  # one DualLQR run in Drake against an oscillating apple; open replay.html in a browser
  duallqr simulate --model model.npz

Each command's --help has its options and examples: duallqr simulate --help."""


def build_parser() -> argparse.ArgumentParser:
    p = _Duallqr(
        prog="duallqr",
        description="DualLQR: learning from demonstration for grasping oscillating apples, in Drake.",
        formatter_class=HelpFormatter,
        epilog="\n\n".join([FIRST_SESSION, OUTPUT, EXIT_STATUSES]),
    )
    p.add_argument("--version", action="version", version="%(prog)s " + __import__("drake_duallqr").__version__)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    p._commands = sub
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--verbose", action="store_true", help="keep Drake's log lines and numpy's warnings on stderr")
    common.add_argument(
        "--quiet", action="store_true", help="no progress or notes on stderr (results, warnings and errors still show)"
    )

    add_core_parsers(sub, common)
    add_robot_parsers(sub, common)
    add_app_parser(sub, common)
    core = list(sub.choices)
    add_experiment_parsers(sub, common)
    study = [name for name in sub.choices if name not in core]
    group_commands(
        p,
        sub,
        [
            ("core commands", core),
            ("study commands (the paper's experiments and beyond, many runs each)", study),
        ],
    )
    return p


def cli_reference() -> str:
    """Markdown CLI reference from the parser's own help (docs/cli.md is generated by it)."""
    import os

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal; fix the width for the docs
    try:
        parser = build_parser()
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parts = [
            "# CLI reference",
            "",
            "Generated from `duallqr --help` by `drake_duallqr.cli.cli_reference()`; a test keeps it current.",
            "",
            "```",
            parser.format_help().rstrip(),
            "```",
            "",
            OUTPUT_RULES,
            "",
            OVERRIDE_RULES,
        ]
        for name, p in sub.choices.items():
            parts += ["", f"## duallqr {name}", "", "```", p.format_help().rstrip(), "```"]
        return "\n".join(parts) + "\n"
    finally:
        if old is None:
            os.environ.pop("COLUMNS")
        else:
            os.environ["COLUMNS"] = old
