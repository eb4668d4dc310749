"""The code's shape: the paper's steps in control.py by name, modules without import cycles.

A reader opens ``control.py`` beside the paper and finds step 1, the
expansion (3c), the subset search (3a) and their loop as methods of
:class:`dmapf.control.Steps`; everything else lives in modules of its own,
and the modules import each other without a cycle (checked at module level,
where an import runs when the module loads).
"""
from __future__ import annotations

import ast
from pathlib import Path
from typing import Dict, List, Optional, Set

from conftest import ROOT

PACKAGE = ROOT / "dmapf"


def imports_of(path: Path, modules: Set[str]) -> Set[str]:
    """The package modules that ``path`` imports at module level."""
    out: Set[str] = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level == 1 and base:
                out.add(base.split(".")[0])
            elif node.level == 1 or base == "dmapf":
                out |= {alias.name for alias in node.names}
            elif base.startswith("dmapf."):
                out.add(base.split(".")[1])
        elif isinstance(node, ast.Import):
            out |= {alias.name.split(".")[1] for alias in node.names if alias.name.startswith("dmapf.")}
    return (out & modules) - {path.stem}


def a_cycle(edges: Dict[str, Set[str]]) -> Optional[List[str]]:
    """One import cycle of ``edges`` (module -> the modules it imports), or None."""
    state: Dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(module: str, path: List[str]) -> Optional[List[str]]:
        state[module] = 1
        for other in sorted(edges[module]):
            if state.get(other) == 1:
                return path + [module, other]
            if other not in state:
                found = visit(other, path + [module])
                if found:
                    return found
        state[module] = 2
        return None

    for module in sorted(edges):
        if module not in state:
            found = visit(module, [])
            if found:
                return found
    return None


def test_the_package_imports_no_cycle() -> None:
    modules = {p.stem for p in PACKAGE.glob("*.py")}
    edges = {p.stem: imports_of(p, modules) for p in PACKAGE.glob("*.py")}
    assert edges["strategies"] >= {"control", "session"}  # the check sees the imports at all
    assert a_cycle(edges) is None, a_cycle(edges)
    assert a_cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]  # and would see a cycle


def test_control_py_holds_the_papers_steps_and_only_them() -> None:
    tree = ast.parse((ROOT / "control.py").read_text())
    classes = [node for node in tree.body if isinstance(node, ast.ClassDef)]
    assert [c.name for c in classes] == ["Steps"]
    methods = {node.name for node in classes[0].body if isinstance(node, ast.FunctionDef)}
    assert {"step1", "subset", "expand", "resolve"} <= methods
    for name in ("control", "session", "strategies", "fleet", "method"):  # the method's classes stay small
        for node in ast.walk(ast.parse((PACKAGE / f"{name}.py").read_text())):
            if isinstance(node, ast.ClassDef):
                assert (node.end_lineno or 0) - node.lineno < 300, (name, node.name)
