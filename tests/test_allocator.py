"""The heap allocator (dmapf/allocator.py): when ``dmapf`` starts itself again
with jemalloc, and that a started process really runs with it and solves alike."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from dmapf import allocator
from dmapf.bench_runner import validate_files

ROOT = Path(__file__).resolve().parent.parent
ARGV = ["/usr/bin/python3", "-m", "dmapf", "x.lp"]


@pytest.fixture
def lib(tmp_path: Path) -> str:
    """A file standing in for a shared library (only its existence is checked)."""
    path = tmp_path / "libjemalloc.so.2"
    path.write_bytes(b"")
    return str(path)


def test_auto_preloads_the_found_library_once(lib: str) -> None:
    env = allocator.command({"PATH": "/bin"}, ARGV, "linux", lib)
    assert env is not None and env["LD_PRELOAD"] == lib and env[allocator.MARK] == lib
    assert env["PATH"] == "/bin"
    # the process started again does not start once more
    assert allocator.command(env, ARGV, "linux", lib) is None


def test_an_existing_preload_is_kept_after_it(lib: str, tmp_path: Path) -> None:
    env = allocator.command({"LD_PRELOAD": "/opt/libfoo.so"}, ARGV, "linux", lib)
    assert env is not None and env["LD_PRELOAD"] == f"{lib} /opt/libfoo.so"
    # an allocator the caller preloaded is the caller's choice
    assert allocator.command({"LD_PRELOAD": "/opt/libtcmalloc.so.4"}, ARGV, "linux", lib) is None
    assert allocator.command({"LD_PRELOAD": lib}, ARGV, "linux", lib) is None


def test_system_missing_library_other_platforms_and_unknown_argv_go_on(lib: str) -> None:
    assert allocator.command({allocator.CHOICE: "system"}, ARGV, "linux", lib) is None
    assert allocator.command({}, ARGV, "linux", None) is None
    assert allocator.command({}, ARGV, "darwin", lib) is None
    assert allocator.command({}, ARGV, "win32", lib) is None
    assert allocator.command({}, [], "linux", lib) is None  # Python 3.9: no sys.orig_argv


def test_a_named_library_is_used_only_if_it_exists(lib: str, tmp_path: Path) -> None:
    env = allocator.command({allocator.CHOICE: lib}, ARGV, "linux", None)
    assert env is not None and env["LD_PRELOAD"] == lib
    assert allocator.command({allocator.CHOICE: str(tmp_path / "missing.so")}, ARGV, "linux", lib) is None


def test_find_looks_in_the_environment_first(tmp_path: Path) -> None:
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "libjemalloc.so.2").write_bytes(b"")
    assert allocator.find_jemalloc([str(tmp_path)]) == str(tmp_path / "lib" / "libjemalloc.so.2")


def _run(env_extra: dict, tmp_path: Path, tag: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in (allocator.CHOICE, allocator.MARK, "LD_PRELOAD")}
    env.update(env_extra)
    out = tmp_path / f"{tag}.lp"
    return subprocess.run([sys.executable, "-m", "dmapf", str(ROOT / "instances" / "figure2.lp"), "--stats",
                           "--out", str(out)], capture_output=True, text=True, env=env, cwd=str(tmp_path),
                          timeout=120)


@pytest.mark.skipif(not sys.platform.startswith("linux") or sys.version_info < (3, 10)
                    or allocator.find_jemalloc([sys.base_prefix, sys.prefix]) is None,
                    reason="jemalloc is not installed here (Debian: apt install libjemalloc2); "
                           "CI installs it (.ci/run)")
def test_dmapf_runs_with_jemalloc_and_solves_as_without(tmp_path: Path) -> None:
    """A real process: the library is mapped (/proc/self/maps, ``--stats``'s Heap
    line), ``system`` keeps glibc's, and both give the same valid plans."""
    jem = _run({}, tmp_path, "jem")
    plain = _run({allocator.CHOICE: "system"}, tmp_path, "plain")
    assert jem.returncode in (10, 30) and plain.returncode == jem.returncode, jem.stderr + plain.stderr
    assert "Heap         : libjemalloc" in jem.stdout
    assert "Heap         : system" in plain.stdout
    res, problems = validate_files(str(ROOT / "instances" / "figure2.lp"), str(tmp_path / "jem.lp"))
    assert problems == [] and res.status == "solved"
    other, problems = validate_files(str(ROOT / "instances" / "figure2.lp"), str(tmp_path / "plain.lp"))
    assert problems == [] and other.plans == res.plans and other.metrics["soc"] == res.metrics["soc"]


def test_in_use_reads_this_process() -> None:
    expected = "system" if "jemalloc" not in os.environ.get("LD_PRELOAD", "") else "libjemalloc"
    assert allocator.in_use().startswith(expected)
