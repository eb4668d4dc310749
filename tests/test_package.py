"""dmapf installs like a package (issue 15.3): a fresh venv, ``pip install <worktree>``, no extras.

The venv lies in a temporary directory and every command runs there, outside
the repository, so nothing can come from the checkout.  The install may use
pip's cache; it needs a package index for clingo and clingo-dl (and
setuptools to build), so without one the test skips -- except on CI
(``CI=true``), where an unreachable index is a failure.  Every plan the
installed dmapf writes goes through :func:`dmapf.validate.validate` of this
checkout.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Dict, List

import pytest

from conftest import OPTIMAL, ROOT, SOLVED
from dmapf.instance import load
from dmapf.result import parse, read
from dmapf.validate import validate

FIGURE2 = ROOT / "instances" / "figure2.lp"
CONSTRAINTS = ROOT / "constraints.txt"
#: the console scripts a plain install must have, and the one it must not
SCRIPTS = ("dmapf", "dmapf-validate", "dmapf-import", "dmapf-render", "dmapf-bench", "dmapf-clingo")


def run(cmd: List[str], cwd: Path, timeout: float = 300, **kw: object) -> subprocess.CompletedProcess:
    """A command with a clean environment (no PYTHONPATH into the checkout)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, **kw)


def fresh_venv(where: Path, source: str) -> Path:
    """A new venv at ``where`` with ``pip install source`` (constrained to the pinned versions); its bin."""
    made = run([sys.executable, "-m", "venv", str(where)], where.parent, timeout=120)
    assert made.returncode == 0, made.stderr
    bin_dir = where / "bin"
    probe = run([str(bin_dir / "python"), "-m", "pip", "index", "versions", "clingo"], where.parent, timeout=120)
    if probe.returncode != 0 and os.environ.get("CI") != "true":
        pytest.skip(f"pip cannot reach a package index here (no network?): {probe.stderr.strip()[-300:]}")
    proc = run([str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "-c", str(CONSTRAINTS), source],
               where.parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return bin_dir


@pytest.fixture(scope="module")
def venv(tmp_path_factory: pytest.TempPathFactory) -> Dict[str, Path]:
    """A fresh venv with dmapf installed from the work tree, and a scratch directory outside the repository."""
    base = tmp_path_factory.mktemp("package")
    bin_dir = fresh_venv(base / "venv", str(ROOT))
    work = base / "work"
    work.mkdir()
    shutil.copy(FIGURE2, work / "figure2.lp")
    purelib = run([str(bin_dir / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], work)
    return {"bin": bin_dir, "work": work, "site": Path(purelib.stdout.strip())}


def test_scripts_and_package_data(venv: Dict[str, Path]) -> None:
    """The console scripts, no ``clingo`` script, no top-level ``control``; encodings and py.typed shipped."""
    for name in SCRIPTS:
        assert (venv["bin"] / name).is_file(), name
    assert not (venv["bin"] / "clingo").exists()
    site = venv["site"]
    assert not (site / "control.py").exists() and not (site / "control").exists()
    assert sorted(p.name for p in (site / "dmapf" / "encodings").glob("*.lp")) == sorted(
        p.name for p in (ROOT / "encodings").glob("*.lp"))
    assert (site / "dmapf" / "encodings" / "reference" / "mapf.lp").is_file()
    assert (site / "dmapf" / "py.typed").is_file() and (site / "dmapf" / "control.py").is_file()
    assert not (site / "dmapf" / "control.py").is_symlink()  # a real file in the wheel


def test_installed_dmapf_solves_and_validates(venv: Dict[str, Path]) -> None:
    """``dmapf figure2.lp`` from outside the repository: solved, and the plan passes both validators."""
    work = venv["work"]
    proc = run([str(venv["bin"] / "dmapf"), "figure2.lp", "--out", "result.lp"], work)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    assert validate(load([str(work / "figure2.lp")]), read(str(work / "result.lp"))) == []
    checked = run([str(venv["bin"] / "dmapf-validate"), "figure2.lp", "result.lp"], work)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    again = run([str(venv["bin"] / "python"), "-m", "dmapf", "figure2.lp", "--out", "again.lp"], work)
    assert again.returncode == proc.returncode, again.stderr
    assert read(str(work / "again.lp")).plans == read(str(work / "result.lp")).plans


def test_python_m_dmapf_help_and_the_library(venv: Dict[str, Path]) -> None:
    """``python -m dmapf --help``; ``import dmapf; dmapf.solve(text)`` in the installed package."""
    work, python = venv["work"], str(venv["bin"] / "python")
    helped = run([python, "-m", "dmapf", "--help"], work)
    assert helped.returncode == 0 and "--strategy" in helped.stdout, helped.stderr
    code = ("import sys, dmapf\nres = dmapf.solve(open('figure2.lp').read())\n"
            "assert 'control' not in sys.modules, 'a top-level control module'\n"
            "print(dmapf.__file__, file=sys.stderr)\nsys.stdout.write(res.text)\n")
    proc = run([python, "-c", code], work)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip().startswith(str(venv["site"]))
    assert validate(load([str(work / "figure2.lp")]), parse(proc.stdout)) == []


def test_missing_extras_are_one_line_hints(venv: Dict[str, Path]) -> None:
    """Without [viz]/[bench]: dmapf-render --png and dmapf-bench --plot say which extra, exit 1; --html works."""
    work, bin_dir = venv["work"], venv["bin"]
    solved = run([str(bin_dir / "dmapf"), "figure2.lp", "--out", "pic.lp"], work)
    assert solved.returncode in (SOLVED, OPTIMAL), solved.stderr
    assert validate(load([str(work / "figure2.lp")]), read(str(work / "pic.lp"))) == []
    png = run([str(bin_dir / "dmapf-render"), "figure2.lp", "pic.lp", "--png", "p.png"], work)
    assert png.returncode == 1 and png.stderr.splitlines()[0].startswith(
        "dmapf-render --png/--gif needs matplotlib, pillow: pip install 'dmapf[viz]'"), png.stderr
    html = run([str(bin_dir / "dmapf-render"), "figure2.lp", "pic.lp", "--html", "p.html"], work)
    assert html.returncode == 0 and (work / "p.html").stat().st_size > 0, html.stderr
    bench = run([str(bin_dir / "dmapf-bench"), "run", "--quick", "--out", "q.csv", "--plot", "q.png"], work)
    assert bench.returncode == 1, bench.stderr
    assert bench.stderr.splitlines() == ["dmapf-bench --plot needs matplotlib: pip install 'dmapf[bench]'"]
    assert not (work / "q.csv").exists()
    launcher = run([str(bin_dir / "dmapf-clingo"), "--version"], work)
    assert launcher.returncode == 0 and launcher.stdout.startswith("clingo version"), launcher.stderr


def test_install_from_a_git_url_records_its_commit(tmp_path: Path) -> None:
    """``pip install git+file://<repo>`` (the committed HEAD): it solves, and the bench provenance names HEAD."""
    if shutil.which("git") is None or run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], ROOT).returncode:
        pytest.skip("not a git checkout")
    head = run(["git", "-C", str(ROOT), "rev-parse", "--short=12", "HEAD"], ROOT).stdout.strip()
    bin_dir = fresh_venv(tmp_path / "venv", f"git+file://{ROOT}")
    shutil.copy(FIGURE2, tmp_path / "figure2.lp")
    proc = run([str(bin_dir / "dmapf"), "figure2.lp", "--out", "result.lp"], tmp_path)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    assert validate(load([str(tmp_path / "figure2.lp")]), read(str(tmp_path / "result.lp"))) == []
    commit = run([str(bin_dir / "python"), "-c", "from dmapf import bench_runner; print(bench_runner.git_commit())"], tmp_path)
    assert commit.stdout.strip() == head, commit.stderr
