"""The tutorial cannot rot: every command of every lesson runs, with its output.

Lessons are ``docs/tutorial/NN-*.md``.  A fenced block opened by
````` ```console ````` holds commands (lines starting with ``$ ``) each
followed by its expected output, up to the next command or the end of the
block.  A line ``...`` in an expected output stands for any number of
lines.  Commands run with ``bash`` in a scratch directory that links
``docs``, ``encodings`` and ``instances`` of the project, with
``.venv/bin`` first on ``PATH`` (``clingo``, ``dmapf``, ...); stdout and
stderr are merged.  A ``dmapf`` command also writes its result (the test
adds ``--out FILE`` if the command has none), which must pass the validator.  Both sides are normalised by :func:`normalise` (the one
place to update when an output format changes).

A lesson that contains the marker ``<!-- test: no-python -->`` is run a
second time with a ``clingo`` that has no Python scripting (clingo_main
without ``enable_python``), so a ``#script`` in it would fail.

Code blocks ````` ```asp ````` (````` ```python `````) whose first line is
``% from PATH`` (``# from PATH``) quote a file: their text must occur in
that file verbatim.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Iterator, List, Optional, Sequence, Tuple

import pytest

from conftest import BIN, ROOT
from dmapf.instance import load
from dmapf.result import read
from dmapf.validate import validate

TUTORIAL = ROOT / "docs" / "tutorial"
LESSONS = sorted(TUTORIAL.glob("[0-9][0-9]-*.md"))
NO_PYTHON = "<!-- test: no-python -->"
ELLIPSIS = "..."
FENCE = re.compile(r"^([ \t]*)```(\w*)[^\n]*\n(.*?)^\1```[ \t]*$", re.S | re.M)

#: a clingo launcher without Python scripting (like a plain clingo binary)
PLAIN_CLINGO = f"""#!{sys.executable}
import sys
from clingo.application import Application, clingo_main


class Clingo(Application):
    program_name = "clingo"


sys.exit(clingo_main(Clingo(), sys.argv[1:]))
"""

Example = Tuple[str, str]  # (command, expected output)


# -- reading the lessons ----------------------------------------------------------

def blocks(text: str, language: str) -> Iterator[str]:
    """The bodies of the fenced blocks of ``language`` (indented ones dedented)."""
    for match in FENCE.finditer(text):
        indent, lang, body = match.groups()
        if lang == language:
            yield "\n".join(line[len(indent):] if line.startswith(indent) else line.lstrip()
                             for line in body.splitlines())


def examples(text: str) -> List[Example]:
    """The commands of a lesson's ``console`` blocks with their expected output."""
    out: List[Example] = []
    for body in blocks(text, "console"):
        command: Optional[str] = None
        expected: List[str] = []
        for line in body.splitlines():
            if line.startswith("$ "):
                if command is not None:
                    out.append((command, "\n".join(expected)))
                command, expected = line[2:].strip(), []
            elif command is not None:
                expected.append(line)
        if command is not None:
            out.append((command, "\n".join(expected)))
    return out


def all_examples() -> List[Tuple[str, int, str, str]]:
    """(lesson file name, index, command, expected) for every lesson."""
    return [(path.name, i, cmd, exp) for path in LESSONS
            for i, (cmd, exp) in enumerate(examples(path.read_text()))]


# -- normalising outputs ----------------------------------------------------------

TIMES = re.compile(r"\d+\.\d+s\b")
ANSWER_TIME = re.compile(r"^(Answer: \d+) \(Time: [^)]*\)")
VERSION = re.compile(r"^clingo version \S+")
PATHS = re.compile(r"(?<![\w.])/\S*/(?=[\w.-]+\.(?:html|gif|png|svg|lp)\b)")
TRACE_PREFIX = re.compile(r"^\[trace\s+[\d.]+s\]\s?")
#: the essential tokens of dmapf's output: events, steps, sets, k, SAT/UNSAT
ESSENTIAL = re.compile(r"event t=\d+|step \w+|\b[CS]=\{[^}]*\}|\bk=\d+|\bhorizon \d+|hit \{[^}]*\}"
                       r"|retimed \{[^}]*\}|\bUNSAT\b|\bSAT\b|status: \w+|^agent \d+(?: \(changed\)|: unplaced)?")


def is_dmapf(command: str) -> bool:
    """Whether a command runs the solver ``dmapf`` (whose wording may change)."""
    return command.split()[0] == "dmapf"


def normalise(command: str, text: str) -> List[str]:
    """The comparable lines of an output (applied to expected and actual alike).

    clingo: timings and the version are blanked and the atoms of an answer
    line are sorted.  dmapf: only the essential tokens of each line are kept
    (event times, steps, C, S, k, SAT/UNSAT, status, changed agents), since
    its trace wording is not a stable interface.  Everywhere: absolute
    paths of written files are cut to the file name, trailing blanks and
    blank lines dropped.
    """
    out: List[str] = []
    answer = False
    for line in text.splitlines():
        line = PATHS.sub("", line.rstrip())
        if is_dmapf(command):
            tokens = ESSENTIAL.findall(TRACE_PREFIX.sub("", line))
            line = " ".join(tokens)
        else:
            line = VERSION.sub("clingo version _", TIMES.sub("_s", ANSWER_TIME.sub(r"\1", line)))
            if answer:
                line = " ".join(sorted(line.split()))
            answer = line.startswith("Answer:")
        if line:
            out.append(line)
    return out


def matches(command: str, expected: str, actual: str) -> bool:
    """Whether ``actual`` fits ``expected``, ``...`` lines standing for any lines."""
    segments: List[List[str]] = [[]]
    for line in expected.splitlines():
        if line.strip() == ELLIPSIS:
            segments.append([])
        else:
            segments[-1].append(line)
    parts = [normalise(command, "\n".join(seg)) for seg in segments]
    lines = normalise(command, actual)
    if len(parts) == 1:
        return lines == parts[0]
    first, *middle, last = parts
    if lines[:len(first)] != first or (last and lines[-len(last):] != last):
        return False
    pos, end = len(first), len(lines) - len(last)
    for part in middle:
        pos = _find(lines, part, pos, end)
        if pos < 0:
            return False
    return pos <= end


def _find(lines: Sequence[str], part: Sequence[str], start: int, end: int) -> int:
    """The index after the first occurrence of ``part`` in ``lines[start:end]``, or -1."""
    for i in range(start, end - len(part) + 1):
        if list(lines[i:i + len(part)]) == list(part):
            return i + len(part)
    return -1


# -- running ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scratch directory with the project's docs, encodings and instances."""
    work = tmp_path_factory.mktemp("tutorial")
    for name in ("docs", "encodings", "instances"):
        (work / name).symlink_to(ROOT / name)
    plain = work / "plain-bin"
    plain.mkdir()
    (plain / "clingo").write_text(PLAIN_CLINGO)
    (plain / "clingo").chmod(0o755)
    return work


def run(command: str, cwd: Path, path_first: Sequence[Path]) -> str:
    """Run a lesson command with bash; stdout and stderr together."""
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(p) for p in path_first] + [env.get("PATH", "")])
    proc = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=120)
    return proc.stdout


def check_result(command: str, cwd: Path, result: Path) -> None:
    """The plans of a lesson's ``dmapf`` run pass the validator.

    The test adds ``--out FILE`` to a command that has none; the instance
    files are the command's ``.lp`` arguments other than the ``--out`` file.
    """
    words = shlex.split(command)[1:]
    files = [w for i, w in enumerate(words) if w.endswith(".lp") and (i == 0 or words[i - 1] != "--out")]
    options = {k: words[words.index(f"--{k.replace('_', '-')}") + 1]
               for k in ("on_goal", "horizon") if f"--{k.replace('_', '-')}" in words}
    problems = validate(load([str(cwd / f) for f in files]), read(str(result)), **options)
    assert problems == [], f"$ {command}: invalid result\n" + "\n".join(problems)


EXAMPLES = all_examples()


@pytest.mark.parametrize("lesson,index,command,expected", EXAMPLES,
                         ids=[f"{name}#{i}" for name, i, _c, _e in EXAMPLES])
def test_command(workspace: Path, lesson: str, index: int, command: str, expected: str) -> None:
    """One command of a lesson prints what the lesson says it prints."""
    bins = [BIN]
    if NO_PYTHON in (TUTORIAL / lesson).read_text():
        bins = [workspace / "plain-bin", BIN]
    words = shlex.split(command)
    if is_dmapf(command) and "--out" in words:
        result = workspace / words[words.index("--out") + 1]
        actual = run(command, workspace, bins)
    else:
        result = workspace / f"validate-{lesson}-{index}.lp"
        actual = run(f"{command} --out {result}" if is_dmapf(command) else command, workspace, bins)
    if is_dmapf(command):
        check_result(command, workspace, result)
    assert matches(command, expected, actual), (
        f"{lesson}, command {index}: $ {command}\n--- expected (normalised)\n"
        + "\n".join(normalise(command, expected)) + "\n--- actual (normalised)\n"
        + "\n".join(normalise(command, actual)) + "\n--- actual\n" + actual)


def test_lessons_exist() -> None:
    """Six numbered lessons, each with commands and exercises with solutions."""
    assert [p.name[:2] for p in LESSONS] == ["01", "02", "03", "04", "05", "06"]
    for path in LESSONS:
        text = path.read_text()
        assert examples(text), f"{path.name} has no console commands"
        assert "## Exercises" in text and "Solution" in text, path.name


@pytest.mark.parametrize("path", LESSONS, ids=[p.name for p in LESSONS])
def test_quoted_encodings(path: Path) -> None:
    """An ``asp`` (``python``) block starting with ``% from FILE`` (``# from FILE``)
    is a verbatim part of FILE."""
    text = path.read_text()
    for body in list(blocks(text, "asp")) + list(blocks(text, "python")):
        first, _, rest = body.partition("\n")
        found = re.match(r"[%#] from (\S+)", first)
        if found:
            source = (ROOT / found.group(1)).read_text()
            assert rest.strip() in source, f"{path.name}: the quote of {found.group(1)} is out of date"


def test_glossary_names_exist() -> None:
    """Every predicate the glossary names for the production encodings occurs in them."""
    encodings = "".join(p.read_text() for p in (ROOT / "encodings").glob("*.lp"))
    table = (TUTORIAL / "README.md").read_text().split("## Glossary", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|") for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    names = set()
    for cells in rows[1:]:  # the first row is the header
        for span in re.findall(r"`([^`]+)`", cells[3]):
            names |= set(re.findall(r"([a-z_]\w*)\s*[(/]", span))
    assert len(names) > 20, names
    missing = sorted(n for n in names if not re.search(rf"\b{n}\s*[(/]", encodings))
    assert not missing, f"glossary names not in encodings/*.lp: {missing}"


def test_no_python_lessons_have_no_scripts() -> None:
    """The lessons marked no-python use only .lp files without #script."""
    for path in LESSONS:
        text = path.read_text()
        if NO_PYTHON not in text:
            continue
        for command, _exp in examples(text):
            for name in re.findall(r"\S+\.lp\b", command):
                file = ROOT / name
                if file.exists() and name.startswith(("docs/", "encodings/")):
                    assert "#script" not in file.read_text(), f"{path.name}: {name} has a #script"


def test_matching() -> None:
    """The comparison itself: timings, sorting, ellipsis, dmapf essentials."""
    out = "clingo version 9.9\nAnswer: 1 (Time: 0.1s)\nb a\nSATISFIABLE\nTime : 0.01s\n"
    assert matches("clingo x.lp", "clingo version 5.8.3\nAnswer: 1\na b\n...\nTime : 0.02s", out)
    assert not matches("clingo x.lp", "Answer: 1\na c\n...", out)
    trace = "[trace   0.1s] step 3a: C={1,2} NC has 0 agents: SAT\n[trace 0.2s]   k=1: UNSAT\n"
    assert matches("dmapf i.lp --trace", "step 3a: C={1,2} (reworded): SAT\n  k=1: UNSAT", trace)
    assert not matches("dmapf i.lp --trace", "step 3a: C={1,2}: SAT\n  k=1: SAT", trace)
    assert matches("dmapf-render a b --html x.html", "/home/me/x.html", "/tmp/w/x.html\n")
