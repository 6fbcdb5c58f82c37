"""The documented tour replays: every `duallqr ...` command of README.md,
docs/getting_started.md and docs/own_demonstrations.md runs as shown, in a scratch folder,
in the order the document gives them (later commands read what earlier ones wrote), and
the output a document shows under a command matches the program's line by line, numbers
aside (a number is any value; the words, units and layout are the program's).

Commands that need what a test cannot give (a real robot, a browser, a server that runs
until stopped, minutes of computing) are listed in SKIP with the test that covers them,
or run scaled down (SCALE: the same command on fewer runs). A YAML block whose first line
is ``# NAME: ...`` is written to NAME first, as a reader would.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = ("README.md", "docs/getting_started.md", "docs/own_demonstrations.md")

#: Documented commands this test does not run, and where they are tested instead.
SKIP = {
    "duallqr simulate --meshcat": "real time in a browser (tests/test_visualization.py, the app's tests)",
    "duallqr execute --robot sim --apple sim": "real time, 19 s (tests/test_execute_cli.py runs it)",
    "duallqr emulate": "a server until stopped (tests/test_rehearsal.py runs it with execute)",
    "duallqr app": "a live page until Ctrl-C (tests/test_app.py serves it, drives it and ends it)",
    "duallqr execute --robot 127.0.0.1": "needs duallqr emulate running (tests/test_rehearsal.py)",
    "duallqr execute --robot 192.168.1.10": "a real UR5e and Motive",
}
#: Mentions in prose of a command family (its full-size run), not a command to type.
PROSE = {"duallqr sweep", "duallqr report", "duallqr grasp", "duallqr --help"}
#: Long commands, run scaled down: the same options on fewer runs, components or trials.
SCALED = {
    "duallqr sweep --preset paper --workers 2": "duallqr sweep --preset paper --workers 2 --controllers dual --rho 0.0"
    " --axes x --amplitudes high --goals central,y+",
    "duallqr train --select --k-min 2 --k-max 12": "duallqr train --select --k-min 2 --k-max 4",
    "duallqr grasp --rho -0.3 --trials 3": "duallqr grasp --rho -0.3 --trials 1",
    "duallqr grasp --model mine.npz --rho=-1.2 --trials 3": "duallqr grasp --model mine.npz --rho=-1.2 --trials 1",
}
NUMBER = re.compile(r"[-+]?(\d+[\d,]*\.?\d*|\.\d+)(e[-+]?\d+)?%?")


def _skeleton(line: str) -> str:
    return " ".join(NUMBER.sub("#", line).split())


def tour(doc: str) -> list:
    """``[(kind, payload, shown)]`` in document order: ``("file", (name, content), None)``
    for a YAML block naming its file; ``("cmds", [commands], [output lines])`` for a bash
    block, or a command named in a heading, with the unlabelled block right after it (the
    output of its commands, in order); ``("cmds", [command], None)`` for a command named
    in the text."""
    items, lines = [], (REPO / doc).read_text().splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            lang, j = line[3:].strip(), i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            body = lines[i + 1 : j]
            named = re.match(r"#\s*([\w.]+):", body[0]) if body else None
            if lang == "yaml" and named:
                items.append(("file", (named.group(1), "\n".join(body) + "\n"), None))
            elif lang == "bash":
                cmds = [_command(re.split(r"\s+#", b)[0]) for b in body]
                cmds = [c for c in cmds if c.split()[:1] == ["duallqr"] and not _placeholder(c)]
                if cmds:
                    items.append(("cmds", cmds, []))
            elif lang == "" and items and items[-1][2] == []:
                items[-1][2].extend(body)  # what the commands above print
            i = j + 1
            continue
        for m in re.finditer(r"`(duallqr [^`]+)`", line):
            cmd = _command(m.group(1))
            if ": error:" not in cmd and cmd not in PROSE and not _placeholder(cmd):
                items.append(("cmds", [cmd], [] if line.startswith("#") else None))
        i += 1
    return items


#: Documented commands whose documented exit status is not 0.
EXIT = {"duallqr": 2}  # bare duallqr: the overview, and status 2 (no command given)


def _command(line: str) -> str:
    """The duallqr part of a shell line: before a pipe, a redirection or a ``&&``."""
    return re.split(r"\s+(?:\||>|&&)\s*", line, maxsplit=1)[0].strip()


def _placeholder(cmd: str) -> bool:
    """A pattern, not a command: a word in capitals (``duallqr COMMAND --help``)."""
    return any(w.isupper() and len(w) > 1 for w in cmd.split()[1:] if not w.startswith("-"))


def _skipped(cmd: str):
    return next((why for prefix, why in SKIP.items() if cmd == prefix or cmd.startswith(prefix + " ")), None)


@pytest.mark.parametrize("doc", DOCS)
def test_the_documented_commands_run_as_shown(doc, tmp_path):
    env = {**os.environ, "COLUMNS": "100"}
    ran, failures, done = 0, [], set()
    for kind, payload, shown in tour(doc):
        if kind == "file":
            name, content = payload
            (tmp_path / name).write_text(content)
            continue
        printed, exact = [], True
        for text in payload:
            if text in done or _skipped(text):
                exact = exact and not _skipped(text)
                continue
            done.add(text)
            cmd = SCALED.get(text, text)
            exact = exact and cmd == text  # a scaled run's numbers and counts differ from the document's
            argv = [sys.executable, "-m", "drake_duallqr.cli", *cmd.split()[1:]]
            r = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
            ran += 1
            printed += (r.stdout + r.stderr).splitlines()
            if r.returncode != EXIT.get(cmd, 0) or "Traceback" in r.stderr:
                failures.append(f"{cmd}: exit {r.returncode}: {r.stderr.strip().splitlines()[-1:] or r.stdout[-200:]}")
        if shown and exact:
            got = {_skeleton(line) for line in printed}
            missing = [line for line in shown if line.strip() and _skeleton(line) not in got]
            if missing:
                failures.append(
                    f"{' / '.join(payload)}: the document shows lines the program does not print: {missing[:3]}"
                )
    assert ran > 0
    assert not failures, f"{doc}:\n" + "\n".join(failures)
