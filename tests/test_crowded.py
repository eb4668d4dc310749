"""The crowded regime (issue 16): step 3c's preference for the plans before the
event (``--keep current``, the default, and the paper's ``--keep none``),
min-change's bound, the warehouse generator's prioritised plans, and the
bench-crowded report.  Every plan goes through the validator; nothing here
measures time.
"""
from __future__ import annotations

from typing import Dict, List

import pytest

from conftest import ROOT, load_text, solve_and_validate
from dmapf import bench_crowded
from dmapf.checks import conflicts
from dmapf.generate import aisles, prioritised
from dmapf.result import Result
from dmapf.validate import validate
from test_conflict import SEED39, SEEDS, check_subset_minimal, conflict_spec, run_recorded, spec_from_text

FIGURE2 = (ROOT / "instances" / "figure2.lp").read_text()


@pytest.mark.parametrize("keep", ["current", "none"])
def test_figure2_either_variant(keep: str) -> None:
    """Both step-3c variants solve Figure 2 with the paper's |S| = 3."""
    res, _code = solve_and_validate(FIGURE2, keep=keep)
    assert res.status == "solved" and res.metrics["subset"] == 3
    assert res.metrics["expansions"] >= 1


def test_paper_variant_stays_minimal() -> None:
    """``--keep none`` (the paper's step 3c) with exact windows: step 3a is minimal."""
    spec = spec_from_text(SEED39)
    res, _code, rounds, _steps = run_recorded(SEED39, strategy="enumerate", keep="none", slack=None)
    assert res.metrics["expansions"] >= 1
    check_subset_minimal(spec, rounds, res)


@pytest.mark.parametrize("seed", SEEDS[:5])
def test_keeping_never_changes_more_than_min_change(seed: int) -> None:
    """With exact windows, neither variant changes fewer agents than min-change's proven optimum."""
    spec = conflict_spec(seed)
    assert spec is not None
    best, _ = solve_and_validate(spec.text(), strategy="min-change", slack=None)
    if best.status != "solved":
        return
    assert best.metrics["changed_proven"] == 1
    for keep in ("current", "none"):
        res, _ = solve_and_validate(spec.text(), strategy="conflict", keep=keep, slack=None)
        assert res.status == "solved" and len(res.changed) >= best.metrics["changed_lb"]


def test_validator_checks_min_change_bound() -> None:
    """``changed_lb`` above ``changed``, or a proven optimum that differs from it, is refused."""
    inst = load_text(FIGURE2)
    res, _ = solve_and_validate(FIGURE2, strategy="min-change")
    assert validate(inst, res) == []
    for lb, proven in ((res.metrics["changed"] + 1, 0), (res.metrics["changed"] - 1, 1), (0, 2)):
        bad = Result(plans=res.plans, status=res.status, changed=res.changed, events=res.events,
                     metrics={**res.metrics, "changed_lb": lb, "changed_proven": proven})
        assert any("changed_lb" in p or "changed_proven" in p for p in validate(inst, bad)), (lb, proven)


#: a 6x4 grid with a wall of obstacles; the prioritised planner must route around earlier agents
PRIORITISED = """\
grid(6,4). makespan(12). obstacle((2,1)). obstacle((2,2)).
agent(1..4).
start(1,(0,0)). goal(1,(5,3)).
start(2,(5,3)). goal(2,(0,0)).
start(3,(0,3)). goal(3,(5,0)).
start(4,(5,0)). goal(4,(1,3)).
"""


def test_prioritised_plans_are_valid() -> None:
    """The warehouse generator's existing plans: collision-free, from start to goal, kept to the end."""
    inst = load_text(PRIORITISED)
    agents = sorted(inst.agents, key=lambda a: a.number)
    plans = prioritised(inst, agents)
    assert plans is not None
    assert not conflicts(plans)
    res = Result(plans=plans, status="solved")
    assert validate(inst, res) == []


def fake(row: str, strategy: str, **values: str) -> Dict[str, str]:
    rec = {c: "" for c in bench_crowded.COLUMNS}
    rec.update(row=row, strategy=strategy, valid="Y", solved="Y", **values)
    return rec


def test_report_compares_with_min_change() -> None:
    records: List[Dict[str, str]] = [
        fake("dense-16x16-70+8-s1", "conflict", time_s="5", changed="6", conflict_set="20", subsets_tried="0"),
        fake("dense-16x16-70+8-s1", "min-change", time_s="60", changed="5", changed_lb="4", changed_proven="0"),
        fake("warehouse-wh-100+10-s1", "conflict", time_s="10", changed="5"),
        fake("warehouse-wh-100+10-s1", "replan-all", time_s="200", changed="90"),
        fake("seed-16x16-70+8-s1", "conflict", time_s="2", conflict_set="20"),
        fake("seed-16x16-70+8-s1", "enumerate", time_s="20", subsets_tried="12", conflict_set="20"),
    ]
    bench_crowded.compare(records)
    assert records[0]["min_change_changed"] == "5" and records[0]["changed_ratio"] == "1.20"
    assert records[0]["min_change_proven"] == "0" and records[0]["min_change_lb"] == "4"
    text = bench_crowded.format_report(records)
    assert "conflict 5.0 s (target <= 10), changed / min-change's changed 1.20 (target <= 1.2): met" in text
    assert "conflict/replan-all time 0.05 (target <= 0.1), changed 4.5% of the team (target <= 10%): met" in text
    assert "enumerate tries 12 subsets; conflict/enumerate time 0.10 (target <= 0.2: met)" in text


def test_rows_are_the_issue_families() -> None:
    rows = bench_crowded.all_rows()
    assert {r.family for r in rows} == {"dense", "seed", "warehouse", "aisles"}
    dense = [r for r in rows if r.family == "dense"]
    assert all(r.n in (16, 20) and 60 <= r.existing <= 100 and 4 <= r.new <= 16 for r in dense)
    wh = [r for r in rows if r.family == "warehouse"]
    assert all(100 <= r.existing <= 200 and 10 <= r.new <= 20 for r in wh)
    assert len({r.id for r in rows}) == len(rows)



@pytest.mark.parametrize("strategy", ["conflict", "enumerate"])
def test_aisles_need_every_parked_robot(strategy: str) -> None:
    """The aisles family: the one new robot must pass all 3 parked robots, so the
    minimum subset is all of them; ``enumerate`` tries every smaller subset of C
    first (C(4,1) + C(4,2) + C(4,3) before the one of size 3 that works)."""
    text = aisles(1, 3, 10, seed=1)
    res, _ = solve_and_validate(text, strategy=strategy, slack=16)
    assert res.status == "solved"
    assert res.metrics["subset"] == 3 and res.metrics["conflict_set"] == 4
    assert sorted(a.number for a in res.changed) == [1, 2, 3]
    if strategy == "enumerate":
        assert res.metrics["subsets_tried"] >= 4 + 6 + 1


def test_aisles_refuses_impossible_layouts() -> None:
    with pytest.raises(ValueError):
        aisles(1, 5, 10, seed=1)  # only 4 pockets in 10 cells


def test_windows_grow_for_an_unsatisfiable_core_only() -> None:
    """At the first bound a parked robot must be back within 4 steps, so step 3c
    cannot plan C together; the bound grows only for the agents of a core, not
    for all of C, and the event is still solved (and valid)."""
    from dmapf.report import EventLog

    log = EventLog()
    res, _ = solve_and_validate(aisles(1, 3, 10, seed=1), log=log)
    assert res.status == "solved"
    conflict = max((len(s.conflict) for s in log.steps if s.kind == "expand"), default=0)
    grown = [s.text for s in log.steps if s.kind == "bound"]
    assert grown and all("detour bound of {" in text for text in grown), grown
    sizes = [len(text.split("detour bound of {", 1)[1].split("}", 1)[0].split(",")) for text in grown]
    assert min(sizes) < conflict, (grown, conflict)
