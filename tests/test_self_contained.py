"""The repository stands on its own: nothing in it points at files outside it or at this
project's internal issue tracker.

* No file names the out-of-repository reference notes (``shared/...``, ``REFERENCE.md``):
  the protocol facts and their public sources live in docs/protocol.md.
* No file cites an issue by number unless the issue is an upstream project's, named with
  its repository just before it (``Universal_Robots_Client_Library issue 86``); the
  upstream projects cited today are :data:`UPSTREAM`. Add a project there only for a
  real upstream citation; for this project's own history, say what changed and why.
* Every ``docs/protocol.md, "Section"`` reference names a heading of docs/protocol.md.
"""

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
THIS = Path(__file__).resolve()
#: What is checked: these directories (recursively) and files, text files only.
SCOPE = ("drake_duallqr", "docs", "README.md", "benchmarks", "tests", "notebooks", "experiments")
SKIP_DIRS = {"__pycache__", ".pytest_cache", ".ipynb_checkpoints"}

#: Upstream projects whose issues the code and docs cite by number.
UPSTREAM = (
    "Universal_Robots_Client_Library",
    "Universal_Robots_ROS_Driver",
    "ur_modern_driver",
    "OpenMathLib/OpenBLAS",
)

OUTSIDE = re.compile(r"shared/|REFERENCE\.md")
ISSUE = re.compile(r"\b[Ii]ssues?[ _-]?\d+\b")
# An upstream name right before the issue, across a line break and comment markers.
UPSTREAM_BEFORE = re.compile(r"(?:" + "|".join(re.escape(u) for u in UPSTREAM) + r")[\s#*>(]*$")
SECTION_REF = re.compile(r"protocol\.md\)?,\s+\"([^\"]+)\"")


def _text_files():
    for name in SCOPE:
        root = REPO / name
        paths = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
        for p in paths:
            if p.resolve() == THIS or SKIP_DIRS.intersection(p.relative_to(REPO).parts):
                continue
            data = p.read_bytes()
            if b"\0" in data:
                continue  # binary (images, models, Parquet)
            try:
                yield p, data.decode("utf-8")
            except UnicodeDecodeError:
                continue


FILES = dict(_text_files())


def _where(path, text, pos):
    return f"{path.relative_to(REPO)}:{text.count(chr(10), 0, pos) + 1}"


def test_the_scope_is_found():
    assert (REPO / "docs" / "protocol.md") in FILES and (REPO / "README.md") in FILES
    assert any(p.suffix == ".ipynb" for p in FILES) and any(p.parts[-2] == "benchmarks" for p in FILES)


def test_no_file_points_outside_the_repository():
    hits = [f"{_where(p, t, m.start())}: {m.group()}" for p, t in FILES.items() for m in OUTSIDE.finditer(t)]
    assert not hits, "cite docs/protocol.md (or the paper by section) instead:\n" + "\n".join(hits)


def test_no_internal_issue_numbers():
    hits = []
    for p, t in FILES.items():
        for m in ISSUE.finditer(t):
            if not UPSTREAM_BEFORE.search(t[max(0, m.start() - 80) : m.start()]):
                hits.append(f"{_where(p, t, m.start())}: {t[max(0, m.start() - 40) : m.end()]!r}")
    assert not hits, (
        "say what and why instead of an internal issue number (or add an upstream project to UPSTREAM):\n"
        + "\n".join(hits)
    )


@pytest.mark.parametrize(
    "text, internal",
    [
        ("Closing note (issue 14)", True),
        ("before issue 12 the preset", True),
        ("see [below](#round-2-issue-11)", True),
        ("results/issue12/", True),
        ("Issues 9 and 11", True),
        ("Universal_Robots_Client_Library issue 86", False),
        ("(OpenMathLib/OpenBLAS issue 536)", False),
        ("ur_modern_driver issues 47 and 110", False),
        ("# Universal_Robots_ROS_Driver\n# issue 116", False),
        ("SomeOtherProject issue 3", True),
        ("the command issued 5 ms later", False),
    ],
)
def test_the_issue_pattern(text, internal):
    found = [m for m in ISSUE.finditer(text) if not UPSTREAM_BEFORE.search(text[max(0, m.start() - 80) : m.start()])]
    assert bool(found) == internal


def test_every_upstream_project_is_still_cited():
    """The allow-list holds only citations that exist."""
    text = "\n".join(FILES.values())
    for u in UPSTREAM:
        assert re.search(re.escape(u) + r"[\s#*>(]*[Ii]ssues? \d+", text), u


def test_protocol_section_references_name_its_headings():
    headings = {
        line.lstrip("#").strip() for line in FILES[REPO / "docs" / "protocol.md"].splitlines() if line.startswith("## ")
    }
    bad = []
    for p, t in FILES.items():
        for m in SECTION_REF.finditer(t):
            name = re.sub(r"\s*\n\s*#?\s*", " ", m.group(1)).strip()
            if name not in headings:
                bad.append(f"{_where(p, t, m.start())}: {name!r}")
    assert not bad, f"not a heading of docs/protocol.md ({sorted(headings)}):\n" + "\n".join(bad)
