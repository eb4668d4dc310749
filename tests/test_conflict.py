"""The conflict-resolution method, checked independently.

Minimality is decided by an oracle of the test's own: "replan only the
agents of S, keep every other plan" is feasible iff, in an instance where
the agents outside S have their plans as ``path/3`` and the agents of S have
none (so they are new at t=0), step 1 succeeds (solved, no expansion,
nothing changed).  With ``slack=None`` (``--slack full``) the windows are
exact, so the oracle is exact.

For the conflict strategy, the state at the final step 3a (the conflict set
C, and the plans everybody follows at that moment: tentative plans for C,
kept plans for NC) is read from the run's public event log (``subset`` steps);
no subset of C smaller than the reported S may be feasible from that state.
For min-change, no set of existing agents smaller than the changed ones may
be feasible with the input paths.
"""
from __future__ import annotations

import random
import subprocess
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import pytest
from clingo.symbol import Number

from conftest import (BIN, ROOT, OPTIMAL, SOLVED, UNSAT, Cell, Plan, STRATEGIES, extend, grid_text, load_text,
                      solve_and_validate, step1_feasible, subsets)
from dmapf.checks import conflicts
from dmapf.report import EventLog
from dmapf.result import read
from dmapf.validate import validate

FIGURE2 = ROOT / "instances" / "figure2.lp"


@dataclass
class Spec:
    """A small grid instance: agents 1..ne have plans, the others are new."""

    w: int
    h: int
    obstacles: List[Cell]
    tasks: Dict[int, Tuple[Cell, Cell]]
    makespan: int
    ne: int
    paths: Dict[int, Plan] = field(default_factory=dict)

    def text(self, paths: Optional[Dict[int, Plan]] = None) -> str:
        return grid_text(self.w, self.h, self.tasks, self.makespan, self.obstacles,
                         paths=self.paths if paths is None else paths)

    @property
    def existing(self) -> List[int]:
        return list(range(1, self.ne + 1))

    @property
    def new(self) -> List[int]:
        return [a for a in self.tasks if a > self.ne]


def conflict_spec(seed: int) -> Optional[Spec]:
    """3-5 existing agents (planned by a plain solve), 1-3 new ones, tight makespan."""
    rng = random.Random(seed)
    w, h = rng.randint(5, 7), rng.randint(5, 7)
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = [c for c in cells if rng.random() < 0.12]
    free = [c for c in cells if c not in obstacles]
    ne, nn = rng.randint(3, 5), rng.randint(1, 3)
    ne = min(ne, 8 - nn)
    pts = rng.sample(free, 2 * (ne + nn))
    tasks = {i + 1: (pts[i], pts[ne + nn + i]) for i in range(ne + nn)}
    inst = load_text(grid_text(w, h, tasks, 0, obstacles))
    dists = [inst.distances(inst.start[a]).get(inst.goal[a]) for a in inst.agents]
    if None in dists:
        return None
    makespan = max(dists)
    if max(dists[ne:]) < makespan - 1:
        return None
    spec = Spec(w, h, obstacles, tasks, makespan, ne)
    plain = grid_text(w, h, {a: tasks[a] for a in spec.existing}, makespan, obstacles)
    res, _code = solve_and_validate(plain)
    if res.status != "solved":
        return None
    spec.paths = {a: res.plans[Number(a)] for a in spec.existing}
    return spec


#: seeds of conflict_spec: most need an expansion (0 does not; 67 is unsolvable)
SEEDS = [0, 2, 20, 39, 43, 44, 59, 62, 67, 76]


@pytest.fixture(scope="module")
def specs() -> Dict[int, Spec]:
    out = {}
    for seed in SEEDS:
        spec = conflict_spec(seed)
        assert spec is not None, seed
        out[seed] = spec
    return out


def spec_from_text(text: str) -> Spec:
    """A :class:`Spec` of a grid instance whose agents 1..ne have paths."""
    inst = load_text(text)
    tasks = {a.number: ((inst.start[a].arguments[0].number, inst.start[a].arguments[1].number),
                        (inst.goal[a].arguments[0].number, inst.goal[a].arguments[1].number))
             for a in inst.agents}
    obstacles = sorted((v.arguments[0].number, v.arguments[1].number) for v in inst.obstacles)
    paths = {a.number: extend(p, inst.makespan) for a, p in inst.paths.items()}
    return Spec(inst.grid[0], inst.grid[1], obstacles, tasks, inst.makespan, len(paths), paths)


def figure2_spec() -> Spec:
    return spec_from_text(FIGURE2.read_text())


# -- the oracle ---------------------------------------------------------------------

def feasible(spec: Spec, kept: Dict[int, Plan]) -> bool:
    """Can every agent without a kept plan be planned with the kept plans fixed?"""
    if conflicts({Number(a): p for a, p in kept.items()}):
        return False  # the kept plans collide among themselves
    return step1_feasible(spec.text(kept))


@dataclass
class Round:
    conflict: List[int]
    nc: List[int]
    plans: Dict[int, Plan]
    ok: bool
    chosen: Optional[List[int]] = None


def run_recorded(text: str, **opts) -> Tuple[object, int, List[Round], list]:
    """Run the solver; each step 3a, and every step, from its event log."""
    log = EventLog()
    res, code = solve_and_validate(text, log=log, snapshots=True, **opts)
    rounds: List[Round] = []
    for i, step in enumerate(log.steps):
        if step.kind != "subset":
            continue
        chosen = None
        if step.sat:
            after = [s for s in log.steps[i + 1:] if s.kind in ("chosen", "subset", "expand")]
            assert after and after[0].kind == "chosen", [s.text for s in log.steps[i:]]
            chosen = [a.number for a in after[0].subset]
            assert len(chosen) == after[0].k
        conflict = [a.number for a in step.conflict]
        plans = {a.number: dict(c) for a, c in step.plans.items()}
        nc = [a for a in sorted(plans) if a not in conflict]
        rounds.append(Round(conflict, nc, plans, bool(step.sat), chosen))
    return res, code, rounds, log.steps


@pytest.fixture(scope="module")
def recorded(specs) -> Dict[int, Tuple[object, int, List[Round], List[str]]]:
    """The conflict strategy with --slack full on every seed, recorded."""
    return {seed: run_recorded(spec.text(), strategy="conflict", slack=None) for seed, spec in specs.items()}


def check_subset_minimal(spec: Spec, rounds: List[Round], res) -> Optional[int]:
    """No subset of the final C smaller than S is feasible; returns |S| (or None)."""
    final = [r for r in rounds if r.ok]
    if not final:
        return None
    assert len(final) == 1  # one event, one successful step 3a
    r = final[0]
    assert set(r.chosen) <= set(r.conflict)
    assert res.metrics["subset"] == len(r.chosen)
    assert res.metrics["conflict_set"] >= len(r.conflict)
    everyone = r.conflict + r.nc
    # the reported S works from the recorded state (the oracle agrees)
    assert feasible(spec, {a: r.plans[a] for a in everyone if a not in r.chosen})
    for smaller in subsets(r.conflict, len(r.chosen)):
        kept = {a: r.plans[a] for a in everyone if a not in smaller}
        assert not feasible(spec, kept), (f"S={sorted(smaller)} suffices but |S|={len(r.chosen)} "
                                          f"was reported; C={r.conflict}\n{spec.text()}")
    return len(r.chosen)


# -- minimality ----------------------------------------------------------------------

@pytest.mark.parametrize("seed", SEEDS)
def test_conflict_subset_is_minimal(seed: int, specs, recorded) -> None:
    spec = specs[seed]
    res, code, rounds, steps = recorded[seed]
    if res.metrics["expansions"] == 0 and res.status == "solved":
        assert res.changed == set() and rounds == []
        return
    assert any(s.kind == "step1" and s.sat is False for s in steps)
    # step 1 failed: the oracle agrees that the new agents cannot be added as they are
    assert not feasible(spec, dict(spec.paths))
    if res.status == "solved":
        k = check_subset_minimal(spec, rounds, res)
        assert k is not None and k >= 1
        # the event log names the final C
        last = [s for s in steps if s.kind == "subset"][-1]
        assert sorted(a.number for a in last.conflict) == sorted(rounds[-1].conflict)


#: conflict_spec(39) as text: two expansions, then C={5,6}; replanning agent 5
#: alone suffices (6 keeps its tentative plan via (2,4),(1,4) to (0,4), 5
#: steps aside over (2,5),(1,5) and returns to (1,4) at t=5)
SEED39 = """\
grid(5,6). makespan(6).
obstacle((1,2)). obstacle((2,2)). obstacle((3,4)). obstacle((0,5)).
agent(1). start(1,(4,5)). goal(1,(4,0)).
agent(2). start(2,(0,2)). goal(2,(3,3)).
agent(3). start(3,(4,1)). goal(3,(0,3)).
agent(4). start(4,(4,2)). goal(4,(2,0)).
agent(5). start(5,(2,4)). goal(5,(1,4)).
agent(6). start(6,(3,2)). goal(6,(0,4)).
agent(7). start(7,(2,3)). goal(7,(3,5)).
path(1,0,(4,5)). path(1,1,(4,4)). path(1,2,(4,3)). path(1,3,(4,2)). path(1,4,(4,1)). path(1,5,(4,0)).
path(2,0,(0,2)). path(2,1,(0,3)). path(2,2,(1,3)). path(2,3,(2,3)). path(2,4,(3,3)).
path(3,0,(4,1)). path(3,1,(3,1)). path(3,2,(2,1)). path(3,3,(1,1)). path(3,4,(0,1)). path(3,5,(0,2)). path(3,6,(0,3)).
path(4,0,(4,2)). path(4,1,(3,2)). path(4,2,(3,1)). path(4,3,(2,1)). path(4,4,(2,0)).
path(5,0,(2,4)). path(5,1,(1,4)).
"""


def test_conflict_subset_is_minimal_after_two_expansions() -> None:
    """Step 3a after repeated expansions: the kept slots follow their current plans only."""
    spec = spec_from_text(SEED39)
    res, _code, rounds, _steps = run_recorded(SEED39, strategy="conflict", slack=None)
    assert res.metrics["expansions"] >= 1
    check_subset_minimal(spec, rounds, res)


def test_some_seeds_need_an_expansion(recorded) -> None:
    expanded = [seed for seed, (res, *_rest) in recorded.items()
                if res.status == "solved" and res.metrics["expansions"] >= 1]
    assert len(expanded) >= len(recorded) // 2, expanded


@pytest.mark.parametrize("seed", SEEDS)
def test_min_change_is_minimal(seed: int, specs) -> None:
    spec = specs[seed]
    res, code = solve_and_validate(spec.text(), strategy="min-change", slack=None)
    if res.status != "solved":
        # then not even replanning everybody works
        assert not feasible(spec, {})
        return
    changed = sorted(a.number for a in res.changed)
    # the reference proves its optimum and says so (metric changed_proven, changed_lb)
    assert res.metrics["changed_proven"] == 1 and res.metrics["changed_lb"] == len(changed), res.metrics
    assert feasible(spec, {a: spec.paths[a] for a in spec.existing if a not in changed})
    for smaller in subsets(spec.existing, len(changed)):
        kept = {a: spec.paths[a] for a in spec.existing if a not in smaller}
        assert not feasible(spec, kept), f"changing {sorted(smaller)} suffices, min-change changed {changed}"


# -- strategies agree ------------------------------------------------------------------

@pytest.mark.parametrize("slack", [4, None], ids=["slack4", "full"])
@pytest.mark.parametrize("seed", SEEDS)
def test_strategies_agree(seed: int, slack, specs) -> None:
    spec = specs[seed]
    results = {}
    for strategy in STRATEGIES:
        results[strategy], _code = solve_and_validate(spec.text(), strategy=strategy, slack=slack)
    statuses = {s: r.status for s, r in results.items()}
    if results["replan-all"].status == "solved":
        assert set(statuses.values()) == {"solved"}, statuses
    assert results["conflict"].metrics["subset"] == results["enumerate"].metrics["subset"]
    assert results["conflict"].metrics["conflict_set"] == results["enumerate"].metrics["conflict_set"]
    if slack is None and results["min-change"].status == "solved":
        # with exact windows no strategy changes fewer existing agents than min-change
        fewest = len(results["min-change"].changed)
        assert all(len(r.changed) >= fewest for r in results.values() if r.status == "solved"), \
            {s: len(r.changed) for s, r in results.items()}


# min-change at the default detour bound on an instance where the conflict
# strategy has to widen the bound (found by a random search: 6x5, 4 existing
# agents, 3 new ones)
WIDEN = """\
grid(6,5). makespan(9).
obstacle((1,0)). obstacle((4,0)). obstacle((3,2)). obstacle((5,2)). obstacle((2,3)). obstacle((4,4)).
agent(1). start(1,(0,3)). goal(1,(0,2)).
agent(2). start(2,(2,2)). goal(2,(1,1)).
agent(3). start(3,(1,2)). goal(3,(4,2)).
agent(4). start(4,(3,3)). goal(4,(3,1)).
agent(5). start(5,(3,0)). goal(5,(0,1)).
agent(6). start(6,(5,4)). goal(6,(0,0)).
agent(7). start(7,(5,3)). goal(7,(4,3)).
path(1,0,(0,3)). path(1,1,(0,2)).
path(2,0,(2,2)). path(2,1,(1,2)). path(2,2,(1,1)).
path(3,0,(1,2)). path(3,1,(1,1)). path(3,2,(2,1)). path(3,3,(3,1)). path(3,4,(4,1)). path(3,5,(4,2)).
path(4,0,(3,3)). path(4,1,(4,3)). path(4,2,(4,2)). path(4,3,(4,1)). path(4,4,(5,1)). path(4,5,(4,1)). path(4,6,(3,1)).
"""


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_widens_the_detour_bound(strategy: str) -> None:
    """A solvable event must not be reported unsolved because of the default slack."""
    full, _ = solve_and_validate(WIDEN, strategy="replan-all", slack=None)
    assert full.status == "solved"
    res, code = solve_and_validate(WIDEN, strategy=strategy)
    assert res.status == "solved" and code in (SOLVED, OPTIMAL), (strategy, res.unplaced)


# -- step 1, and the infeasible case ------------------------------------------------------

def plan_lines(res, agents: Sequence[int]) -> List[str]:
    return [line for line in res.text().splitlines()
            if line.startswith("plan(") and int(line[5:].split(",")[0]) in agents]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_step1_success_keeps_existing_plans_byte_identical(strategy: str) -> None:
    # agent 3 joins far from the plans of 1 and 2
    text = grid_text(5, 5, {1: ((0, 0), (4, 0)), 2: ((0, 1), (0, 4)), 3: ((4, 4), (2, 2))}, 6, paths={
        1: {t: f"({t},0)" for t in range(5)}, 2: {0: "(0,1)", 1: "(0,2)", 2: "(0,3)", 3: "(0,4)"}})
    res, code = solve_and_validate(text, strategy=strategy, expect="solved")
    assert res.changed == set() and res.metrics["changed"] == 0
    assert res.metrics["expansions"] == 0
    expected = []
    inst = load_text(text)
    for a in (1, 2):
        for t, v in sorted(extend(inst.paths[Number(a)], 6).items()):
            expected.append(f"plan({a},{t},{v}).")
    assert plan_lines(res, [1, 2]) == expected
    assert res.plans[Number(3)][6] == load_text(text).goal[Number(3)]


@pytest.mark.parametrize("seed", SEEDS)
def test_step1_success_on_random_seeds(seed: int, specs) -> None:
    spec = specs[seed]
    res, _code = solve_and_validate(spec.text(), strategy="conflict")
    if res.metrics["expansions"] == 0 and res.status == "solved":
        expected = [f"plan({a},{t},{v})." for a in spec.existing
                    for t, v in sorted(extend(spec.paths[a], spec.makespan).items())]
        assert plan_lines(res, spec.existing) == expected
        assert res.changed == set()


#: a 1-wide corridor: agent 1 parks in the middle for good, agent 2 must cross it
CORRIDOR = grid_text(5, 1, {1: ((2, 0), (2, 0)), 2: ((0, 0), (4, 0))}, 8, paths={1: {0: "(2,0)"}})


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_infeasible_new_agent_is_unplaced(strategy: str) -> None:
    res, code = solve_and_validate(CORRIDOR, strategy=strategy, expect="unsolved")
    assert code == UNSAT
    assert res.unplaced == [Number(2)] and Number(2) not in res.plans
    assert res.plans[Number(1)] == extend(load_text(CORRIDOR).paths[Number(1)], 8)
    assert res.changed == set()
    assert res.events and res.events[-1][1] == "unsolved"


def test_infeasible_new_agent_cli(tmp_path) -> None:
    inst = tmp_path / "corridor.lp"
    inst.write_text(CORRIDOR)
    out = tmp_path / "res.lp"
    proc = subprocess.run([str(BIN / "dmapf"), str(inst), "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == UNSAT, proc.stderr
    res = read(str(out))
    assert validate(load_text(CORRIDOR), res) == []
    assert res.status == "unsolved" and res.unplaced == [Number(2)]


# -- Figure 2 ----------------------------------------------------------------------------

def test_figure2_trace(tmp_path) -> None:
    out = tmp_path / "res.lp"
    proc = subprocess.run([str(BIN / "dmapf"), str(FIGURE2), "--trace", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    for needle in ("step 1", "step 3c", "step 3a", "|S|=3"):
        assert needle in proc.stderr, (needle, proc.stderr)
    res = read(str(out))
    assert validate(load_text(FIGURE2.read_text()), res) == []
    assert res.status == "solved"
    assert res.metrics["expansions"] >= 1 and res.metrics["subset"] == 3


def test_figure2_minimal() -> None:
    spec = figure2_spec()
    assert spec.ne == 4 and spec.new == [5, 6, 7]
    assert not feasible(spec, dict(spec.paths))  # step 1 fails
    res, _code, rounds, _steps = run_recorded(FIGURE2.read_text(), strategy="conflict", slack=None)
    assert check_subset_minimal(spec, rounds, res) == 3
    # and no two existing agents suffice either (the global minimum is three)
    for smaller in subsets(spec.existing, 3):
        assert not feasible(spec, {a: spec.paths[a] for a in spec.existing if a not in smaller})


@pytest.mark.parametrize("seed", [46, 58])
def test_step_3a_asks_directly_when_the_expansion_budget_runs_out(seed: int) -> None:
    """Step 3a's question "can all of C be replanned?" is answered by step 3c's
    optimisation; where ``--expand-budget`` stops that before its optimum is
    proven, a plan with collisions proves nothing, and 3a asks directly (on
    these seeds with a budget of 1, some such round has a plan without any)."""
    spec = conflict_spec(seed)
    res, _code, rounds, _steps = run_recorded(spec.text(), strategy="conflict", slack=None, expand_budget=1)
    for r in rounds:  # each answer, against the oracle: the NC plans kept, all of C replanned
        assert r.ok == feasible(spec, {a: r.plans[a] for a in r.nc}), (r.conflict, r.ok)
    assert check_subset_minimal(spec, rounds, res) is not None
