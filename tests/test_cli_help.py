"""``duallqr``'s help as a new user meets it: every command described, with examples that
parse; every option explained; the overview in two groups; no command, a mistyped
command or option, each a usage error that says what to do."""

import argparse
import re
import shlex
import subprocess
import sys

import pytest

from drake_duallqr.cli.entry import _join_negative_values
from drake_duallqr.cli.help import example_commands
from drake_duallqr.cli.parser import build_parser

CORE = ["demos", "train", "show", "simulate", "execute", "emulate", "app"]
STUDY = ["sweep", "grasp", "ablation", "beyond", "sensitivity", "attribution", "report"]


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", *args], capture_output=True, text=True, timeout=120
    )


def _commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def test_the_two_groups_hold_every_command():
    assert sorted(CORE + STUDY) == sorted(_commands()[1])


@pytest.mark.parametrize("name", CORE + STUDY)
def test_every_command_has_a_description_and_examples_that_parse(name):
    _, commands = _commands()
    command = commands[name]
    assert command.description and len(command.description) > 80, name
    examples = example_commands(command)
    assert examples, f"duallqr {name} --help shows no example"
    assert f"duallqr {name}" in " ".join(examples)
    for line in examples:
        argv = _join_negative_values(shlex.split(line)[1:])  # as entry.main reads them
        try:
            build_parser().parse_args(argv)
        except SystemExit as exc:
            pytest.fail(f"example {line!r} does not parse (exit {exc.code})")


@pytest.mark.parametrize("name", CORE + STUDY)
def test_every_option_has_help(name):
    command = _commands()[1][name]
    bare = [a.option_strings or [a.dest] for a in command._actions if not a.help]
    assert not bare, f"duallqr {name}: options without help: {bare}"


def test_the_examples_of_the_overview_parse():
    parser, _ = _commands()
    examples = example_commands(parser)
    assert len(examples) >= 3
    for line in examples:
        build_parser().parse_args(shlex.split(line)[1:])


def test_the_overview_lists_the_commands_in_two_groups():
    text = build_parser().format_help()
    core, study = text.index("core commands:"), text.index("study commands")
    assert core < study < text.index("\noptions:")
    for name in CORE:
        assert core < text.index(f"\n  {name} ") < study, name
    for name in STUDY:
        assert re.search(rf"\n  {name}\s", text[study:]), name
    assert "positional arguments" not in text and "a first session:" in text and "exit status:" in text


def test_no_command_prints_the_overview_on_stdout_and_exits_2():
    r = run()
    assert r.returncode == 2
    assert r.stdout == run("--help").stdout  # the overview, as --help prints it
    assert r.stderr == "duallqr: error: a command is needed (duallqr --help lists them)\n"


def test_a_mistyped_command_gets_a_suggestion():
    r = run("simulte")
    assert (r.returncode, r.stdout) == (2, "")
    assert r.stderr == "duallqr: error: unknown command 'simulte' (did you mean 'simulate'?)\n"
    r = run("frobnicate")
    assert r.returncode == 2 and r.stderr.startswith(
        "duallqr: error: unknown command 'frobnicate' (the commands: demos,"
    )
    assert r.stderr.count("\n") == 1


def test_a_mistyped_option_gets_a_suggestion(cli_main):
    r = cli_main("simulate", "--contoller", "inf")
    assert r.rc == 2
    assert r.err == "duallqr simulate: error: unrecognized arguments: --contoller inf (did you mean --controller?)\n"
    r = cli_main("train", "--kmax=3")
    assert r.rc == 2 and r.err.endswith("(did you mean --k-max?)\n")
    r = cli_main("demos", "--frobnicate")  # nothing close: where to look
    assert r.rc == 2
    assert r.err == "duallqr demos: error: unrecognized arguments: --frobnicate (see duallqr demos --help)\n"


def test_help_and_version_still_win():
    r = run("--help")
    assert r.returncode == 0 and "core commands:" in r.stdout and r.stderr == ""
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("duallqr ")
    r = run("simulate", "--help")
    assert r.returncode == 0 and "examples:" in r.stdout and "\n  duallqr simulate\n" in r.stdout


@pytest.fixture
def cli_main(capfd):
    """``duallqr ARGS`` in this process: (exit status, stdout, stderr)."""
    from types import SimpleNamespace

    from drake_duallqr.cli import main

    def call(*args):
        capfd.readouterr()
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:
            rc = exc.code
        out, err = capfd.readouterr()
        return SimpleNamespace(rc=rc, out=out, err=err)

    return call
