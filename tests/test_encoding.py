"""Encoding-level tests (clintest) of encodings/*.lp on hand-written slot facts.

The programs below load the five encodings and add the facts control.py
would write for a slot (``slot/4``, ``reach/4``, ``slot_goal/2``, ``prev/5``,
``xprev/5``) and for plan versions (``hold/3``).  :class:`Parts` is a
clintest solver that grounds the parametrised parts (``slot(p)``,
``hold(j)``, ``keep(p,j)``, ``budget(r,k)``) and assigns the externals the
way the control does.  The chain facts ``prev/5``/``xprev/5`` are computed
here independently of control.py (:func:`chain_facts`).

The last tests compare the windows of :meth:`dmapf.state.State.window` with a
brute-force search over time-expanded states.
"""
from __future__ import annotations

import random
from typing import Dict, List, Optional, Sequence, Set, Tuple

import clingo
import clingo.ast
import pytest
from clingo.symbol import Function, Number, Symbol
from clintest.assertion import Contains, Equals, Not as NotA, SupersetOf, True_ as TrueA
from clintest.quantifier import All, Any, Exact
from clintest.solver import Solver
from clintest.test import And, Assert, Test

from conftest import load_text, time_expanded
from dmapf.grounding import ENCODINGS
from dmapf.parts import Parts as PartsRegistry
from dmapf.state import Bound, State

Window = Dict[Tuple[int, int], Tuple[int, int]]


class Parts(Solver):
    """A clintest solver over the encodings with parts and externals.

    ``facts`` go to ``base``; ``slots``/``holds`` are the parameters of
    ``slot(p)``/``hold(j)``; ``keeps`` are ``(p, j)`` pairs; ``budgets``
    ``(r, k)`` pairs.  ``externals`` maps external atoms (as text) to a
    truth value; by default every slot is a candidate and every hold fixed.
    ``assumptions`` are ``(atom text, bool)`` pairs for the solve call.
    """

    def __init__(self, facts: str, slots: Sequence[int] = (), holds: Sequence[int] = (),
                 keeps: Sequence[Tuple[int, int]] = (), budgets: Sequence[Tuple[int, int]] = (),
                 externals: Optional[Dict[str, bool]] = None,
                 assumptions: Sequence[Tuple[str, bool]] = (), optimize: bool = False) -> None:
        self.facts, self.slots, self.holds, self.keeps = facts, slots, holds, keeps
        self.budgets, self.assumptions, self.optimize = budgets, assumptions, optimize
        self.externals = {f"candidate({p})": True for p in slots}
        self.externals.update({f"fixed({j})": True for j in holds})
        self.externals.update(externals or {})

    def control(self) -> clingo.Control:
        """The grounded control with the externals assigned."""
        ctl = clingo.Control(["0", "--warn=none"] + ([] if self.optimize else ["--opt-mode=ignore"]))
        for path in ENCODINGS:
            ctl.load(path)
        ctl.add("base", [], self.facts)
        parts = [("base", [])]
        parts += [("slot", [Number(p)]) for p in self.slots]
        parts += [("hold", [Number(j)]) for j in self.holds]
        parts += [("keep", [Number(p), Number(j)]) for p, j in self.keeps]
        parts += [("budget", [Number(r), Number(k)]) for r, k in self.budgets]
        ctl.ground(parts)
        for atom, value in self.externals.items():
            ctl.assign_external(clingo.parse_term(atom), value)
        return ctl

    def solve(self, test: Test) -> None:
        ctl = self.control()
        assumptions = [(clingo.parse_term(a), v) for a, v in self.assumptions]
        if not test.outcome().is_certain():
            ctl.solve(assumptions=assumptions, on_model=test.on_model, on_unsat=test.on_unsat,
                      on_core=test.on_core, on_statistics=test.on_statistics, on_finish=test.on_finish)


def vt(x: int, y: int) -> str:
    return f"({x},{y})"


Part = Tuple  # ("slot", p, agent, t0, te, goal, window) or ("hold", j, cells)


def _stays(cells: Sequence[Tuple[int, Tuple[int, int]]]) -> Dict[Tuple[int, int], List[Tuple[int, int]]]:
    """Maximal intervals a plan spends on each vertex."""
    out: Dict[Tuple[int, int], List[Tuple[int, int]]] = {}
    last = None
    for t, v in sorted(cells):
        if last is not None and last[0] == v and last[2] == t - 1:
            out[v][-1] = (out[v][-1][0], t)
            last = (v, last[1], t)
        else:
            out.setdefault(v, []).append((t, t))
            last = (v, t, t)
    return out


def _runs(steps: Sequence[int]) -> List[Tuple[int, int]]:
    """Sorted steps as maximal intervals."""
    out: List[Tuple[int, int]] = []
    for t in sorted(steps):
        if out and out[-1][1] == t - 1:
            out[-1] = (out[-1][0], t)
        else:
            out.append((t, t))
    return out


def _intervals(part: Part):
    """(kind, id, {v: [(lo,hi)]}, {u: [(xlo,xhi)]}) of a slot or a plan version.

    A crossing of edge {U,W} at step T is filed under U, its smaller end (on
    a grid W is (x+1,y) or (x,y+1)).  A slot may cross it at T where its
    window has U at T-1 and W at T, or W at T-1 and U at T (T within
    t0+1..te); a plan version at U at lo..hi may cross from or into U at
    max(lo,first+1)..min(hi+1,last).
    """
    if part[0] == "hold":
        _kind, p, cells = part
        items = list(enumerate(cells)) if not isinstance(cells, dict) else list(cells.items())
        vert = _stays(items)
        first, last = min(t for t, _v in items), max(t for t, _v in items)
        cross: Dict[Tuple[int, int], List[Tuple[int, int]]] = {}
        for v, ivs in vert.items():
            for lo, hi in ivs:
                xlo, xhi = max(lo, first + 1), min(hi + 1, last)
                if xlo <= xhi:
                    cross.setdefault(v, []).append((xlo, xhi))
        return "hold", p, vert, cross
    _kind, p, _agent, t0, te, _goal, window = part
    cross = {}
    for (x, y), (lo, hi) in window.items():
        steps = set()
        for w in ((x + 1, y), (x, y + 1)):
            if w in window:
                lw, hw = window[w]
                steps |= {t for t in range(t0 + 1, te + 1)
                          if (lo <= t - 1 <= hi and lw <= t <= hw) or (lw <= t - 1 <= hw and lo <= t <= hi)}
        if steps:
            cross[(x, y)] = _runs(sorted(steps))
    return "slot", p, {v: [iv] for v, iv in window.items()}, cross


def chain_facts(parts: Sequence[Part]) -> str:
    """The chain facts of slots and plan versions, given in grounding order.

    For each vertex and time a part may occupy (or cross at), its
    predecessor on a chain is the latest earlier part of that chain's kind
    covering that vertex and time: ``prev``/``xprev`` (slot after slot),
    ``hprev``/``hxprev`` (slot after plan version), ``hold_prev``/
    ``hold_xprev`` (plan version after plan version), ``hold_sprev``/
    ``hold_sxprev`` (plan version after slot).  Computed here without
    control.py.
    """
    names = {("slot", "slot"): ("prev", "xprev"), ("slot", "hold"): ("hprev", "hxprev"),
             ("hold", "hold"): ("hold_prev", "hold_xprev"), ("hold", "slot"): ("hold_sprev", "hold_sxprev")}
    lines: List[str] = []
    done: List = []

    def runs(name: str, p: int, v, lo: int, hi: int, earlier: List[Tuple[int, Dict]]) -> None:
        current = None
        for t in range(lo, hi + 2):
            q = None
            if t <= hi:
                for q2, table in reversed(earlier):
                    if any(a <= t <= b for a, b in table.get(v, ())):
                        q = q2
                        break
            if current is not None and (q != current[2] or t > hi):
                lines.append(f"{name}({p},{vt(*v)},{current[0]},{current[1]},{current[2]}).")
                current = None
            if q is not None:
                current = (current[0], t, q) if current else (t, t, q)

    for part in parts:
        kind, p, vert, cross = _intervals(part)
        for other in ("slot", "hold"):
            name, xname = names[(kind, other)]
            earlier_v = [(q, vv) for k, q, vv, _x in done if k == other]
            earlier_x = [(q, xx) for k, q, _v, xx in done if k == other]
            for v, ivs in vert.items():
                for lo, hi in ivs:
                    runs(name, p, v, lo, hi, earlier_v)
            for v, ivs in cross.items():
                for lo, hi in ivs:
                    runs(xname, p, v, lo, hi, earlier_x)
        done.append((kind, p, vert, cross))
    return "\n".join(lines)


def facts_of(parts: Sequence[Part]) -> str:
    """Facts of slots and plan versions (cells from t=0), with their chains."""
    lines = []
    for part in parts:
        if part[0] == "slot":
            _k, p, agent, t0, te, goal, window = part
            lines.append(f"slot({p},{agent},{t0},{te}).")
            if goal is not None:
                lines.append(f"slot_goal({p},{vt(*goal)}).")
            for v, (lo, hi) in window.items():
                lines.append(f"reach({p},{vt(*v)},{lo},{hi}).")
        else:
            _k, j, cells = part
            lines += [f"hold({j},{vt(*c)},{t})." for t, c in enumerate(cells)]
    lines.append(chain_facts(parts))
    return "\n".join(lines) + "\n"


def slot_facts(slots: Sequence[Tuple[int, str, int, int, Optional[Tuple[int, int]], Window]]) -> str:
    """Facts of slots ``(p, agent, t0, te, goal, window)`` with their chains."""
    return facts_of([("slot",) + tuple(s) for s in slots])


def with_hold(cells: Sequence[Tuple[int, int]], slots, hold_first: bool = True) -> str:
    """Facts of plan version 0 (at ``cells`` from t=0) and slots, in either grounding order."""
    parts = [("slot",) + tuple(s) for s in slots]
    hold = [("hold", 0, list(cells))]
    return facts_of(hold + parts if hold_first else parts + hold)


def at(p: int, c: Tuple[int, int], t: int) -> str:
    return f"at({p},{vt(*c)},{t})"


UNSAT = Assert(Exact(0), TrueA())
SAT = Assert(Any(), TrueA())


def run(test: Test, solver: Solver) -> None:
    solver.solve(test)
    test.assert_()


# a line of three cells and the two forced single-step moves towards (1,0)
LINE3 = "grid(3,1).\n"
TO_MIDDLE = [(0, "a", 0, 1, (1, 0), {(0, 0): (0, 0), (1, 0): (1, 1)}),
             (1, "b", 0, 1, (1, 0), {(2, 0): (0, 0), (1, 0): (1, 1)})]


# -- conflicts between slots -------------------------------------------------------

def test_vertex_conflict_between_slots_is_rejected() -> None:
    facts = LINE3 + slot_facts(TO_MIDDLE)
    assert "prev(1,(1,0),1,1,0)." in facts  # slot 1 continues slot 0's chain on (1,0)
    run(UNSAT, Parts(facts, slots=[0, 1]))
    # each slot alone is fine: the conflict is what makes it unsatisfiable
    run(Assert(All(), SupersetOf({at(1, (2, 0), 0), at(1, (1, 0), 1)})),
        Parts(facts, slots=[0, 1], externals={"candidate(0)": False}))
    run(Assert(All(), SupersetOf({at(0, (0, 0), 0), at(0, (1, 0), 1)})),
        Parts(facts, slots=[0, 1], externals={"candidate(1)": False}))


def test_vertex_conflict_with_three_slots_on_one_chain() -> None:
    # three slots may each be at (1,1) from t=1 on; the chain links 2 -> 1 -> 0
    def win(s):
        return {s: (0, 1), (1, 1): (1, 2)}
    three = [(0, "a", 0, 2, (1, 1), win((0, 1))), (1, "b", 0, 2, (1, 1), win((2, 1))),
             (2, "c", 0, 2, (1, 1), win((1, 0)))]
    facts = "grid(3,2).\n" + slot_facts(three)
    assert "prev(2,(1,1),1,2,1)." in facts
    # all three must end at (1,1): impossible; any two as well
    run(UNSAT, Parts(facts, slots=[0, 1, 2]))
    run(UNSAT, Parts(facts, slots=[0, 1, 2], externals={"candidate(1)": False}))
    # the first and the last slot may pass (1,1) one after the other if neither stays
    passing = [(0, "a", 0, 2, None, {(0, 1): (0, 2), (1, 1): (1, 2)}),
               (1, "b", 0, 2, None, {(2, 1): (0, 2)}),
               (2, "c", 0, 2, None, {(1, 0): (0, 2), (1, 1): (1, 2)})]
    facts = "grid(3,2).\n" + slot_facts(passing)
    assert "prev(2,(1,1),1,2,0)." in facts
    run(And(SAT, Assert(All(), NotA(And_atoms(at(0, (1, 1), 1), at(2, (1, 1), 1))))),
        Parts(facts, slots=[0, 1, 2]))
    run(Assert(Any(), SupersetOf({at(0, (1, 1), 1), at(2, (1, 1), 2)})), Parts(facts, slots=[0, 1, 2]))


def And_atoms(*atoms: str):
    from clintest.assertion import And as AndA
    return AndA(*(Contains(a) for a in atoms))


def test_swap_between_slots_is_rejected() -> None:
    slots = [(0, "a", 0, 1, (1, 0), {(0, 0): (0, 0), (1, 0): (1, 1)}),
             (1, "b", 0, 1, (0, 0), {(1, 0): (0, 0), (0, 0): (1, 1)})]
    facts = "grid(2,1).\n" + slot_facts(slots)
    assert "xprev(1,(0,0),1,1,0)." in facts
    run(UNSAT, Parts(facts, slots=[0, 1]))
    run(SAT, Parts(facts, slots=[0, 1], externals={"candidate(0)": False}))


def test_swap_in_the_middle_of_a_corridor_is_rejected() -> None:
    # a and b must cross each other in a 1-wide corridor of 4 cells
    wa = {(0, 0): (0, 0), (1, 0): (1, 1), (2, 0): (2, 2), (3, 0): (3, 3)}
    wb = {(3, 0): (0, 0), (2, 0): (1, 1), (1, 0): (2, 2), (0, 0): (3, 3)}
    facts = "grid(4,1).\n" + slot_facts([(0, "a", 0, 3, (3, 0), wa), (1, "b", 0, 3, (0, 0), wb)])
    run(UNSAT, Parts(facts, slots=[0, 1]))


def test_following_is_allowed() -> None:
    # a leaves (1,0) for (2,0) while b enters (1,0) from (0,0)
    slots = [(0, "a", 0, 1, (2, 0), {(1, 0): (0, 0), (2, 0): (1, 1)}),
             (1, "b", 0, 1, (1, 0), {(0, 0): (0, 0), (1, 0): (1, 1)})]
    facts = LINE3 + slot_facts(slots)
    expected = {at(0, (1, 0), 0), at(0, (2, 0), 1), at(1, (0, 0), 0), at(1, (1, 0), 1),
                "replan(0)", "replan(1)"}
    run(And(Assert(Exact(1), TrueA()), Assert(All(), Equals(expected))),
        Parts(facts, slots=[0, 1], assumptions=[("replan(0)", True), ("replan(1)", True)]))


def test_rotation_is_allowed() -> None:
    # four agents rotate around the 2x2 square in one step: no vertex, no swap conflict
    ring = [(0, 0), (1, 0), (1, 1), (0, 1)]
    slots = [(i, f"r{i}", 0, 1, ring[(i + 1) % 4], {ring[i]: (0, 0), ring[(i + 1) % 4]: (1, 1)})
             for i in range(4)]
    facts = "grid(2,2).\n" + slot_facts(slots)
    expected = {at(i, ring[(i + 1) % 4], 1) for i in range(4)}
    run(And(SAT, Assert(All(), SupersetOf(expected))), Parts(facts, slots=[0, 1, 2, 3]))


ORDERS = pytest.mark.parametrize("hold_first", [True, False], ids=["hold-then-slot", "slot-then-hold"])


def hit_atom(hold_first: bool, t: int, place: str) -> str:
    """The collision atom at a place: the part grounded later reports it."""
    return f"hit(0,{place},{t})" if hold_first else f"hit_h(0,{place},{t})"


@ORDERS
def test_following_a_fixed_plan_is_allowed(hold_first: bool) -> None:
    facts = LINE3 + with_hold([(1, 0), (2, 0)], [(0, "b", 0, 1, (1, 0), {(0, 0): (0, 0), (1, 0): (1, 1)})],
                              hold_first)
    assert ("hprev(0,(1,0),1,1,0)." if hold_first else "hold_sprev(0,(1,0),1,1,0).") not in facts
    run(And(SAT, Assert(All(), SupersetOf({at(0, (1, 0), 1)}))), Parts(facts, slots=[0], holds=[0]))


def test_waiting_is_allowed() -> None:
    # one agent, one step to go, two steps of time: move at t=1 or wait and move at t=2
    facts = "grid(2,1).\n" + slot_facts([(0, "a", 0, 2, (1, 0), {(0, 0): (0, 1), (1, 0): (1, 2)})])
    solver = Parts(facts, slots=[0], assumptions=[("replan(0)", True)])
    run(And(Assert(Exact(2), TrueA()), Assert(Any(), Contains(at(0, (0, 0), 1))),
            Assert(Any(), Contains(at(0, (1, 0), 1)))), solver)


@ORDERS
def test_waiting_is_forced_by_a_fixed_plan(hold_first: bool) -> None:
    # the fixed agent sits on (1,0) until t=1, so b waits at (0,0) and follows at t=2
    facts = LINE3 + with_hold([(1, 0), (1, 0), (2, 0)],
                              [(0, "b", 0, 2, (1, 0), {(0, 0): (0, 1), (1, 0): (1, 2)})], hold_first)
    expected = {at(0, (0, 0), 0), at(0, (0, 0), 1), at(0, (1, 0), 2), "replan(0)"}
    run(And(Assert(Exact(1), TrueA()), Assert(All(), Equals(expected))),
        Parts(facts, slots=[0], holds=[0], assumptions=[("replan(0)", True)]))
    # an unfixed plan version does not constrain anybody
    run(Assert(Exact(2), TrueA()),
        Parts(facts, slots=[0], holds=[0], externals={"fixed(0)": False}, assumptions=[("replan(0)", True)]))


def test_jump_is_rejected() -> None:
    facts = LINE3 + slot_facts([(0, "a", 0, 1, (2, 0), {(0, 0): (0, 0), (2, 0): (1, 1)})])
    run(UNSAT, Parts(facts, slots=[0]))


@ORDERS
def test_conflicts_with_fixed_plans_are_rejected_or_soft(hold_first: bool) -> None:
    # the fixed plan goes (1,0) -> (0,0); the slot must go (0,0) -> (1,0): a swap
    swap = "grid(2,1).\n" + with_hold([(1, 0), (0, 0)], [(0, "a", 0, 1, (1, 0), {(0, 0): (0, 0), (1, 0): (1, 1)})],
                                      hold_first)
    assert ("hxprev(0,(0,0),1,1,0)." if hold_first else "hold_sxprev(0,(0,0),1,1,0).") in swap
    run(UNSAT, Parts(swap, slots=[0], holds=[0]))
    run(And(SAT, Assert(All(), Contains(hit_atom(hold_first, 1, "swap((0,0),(1,0))")))),
        Parts(swap, slots=[0], holds=[0], externals={"soft": True}))
    run(SAT, Parts(swap, slots=[0], holds=[0], externals={"fixed(0)": False}))
    # a fixed plan sitting on the slot's goal: a vertex conflict at t=1
    sit = LINE3 + with_hold([(1, 0), (1, 0)], TO_MIDDLE[:1], hold_first)
    run(UNSAT, Parts(sit, slots=[0], holds=[0]))
    run(And(SAT, Assert(All(), Contains(hit_atom(hold_first, 1, "(1,0)")))),
        Parts(sit, slots=[0], holds=[0], externals={"soft": True}))
    run(SAT, Parts(sit, slots=[0], holds=[0], externals={"fixed(0)": False}))


def test_fixed_plans_chain_among_themselves() -> None:
    # two plan versions at (1,0) at t=1 (the second continues the first's
    # chain); a later slot must see the fixed one, whichever it is
    parts = [("hold", 0, [(0, 0), (1, 0)]), ("hold", 1, [(2, 0), (1, 0)]),
             ("slot", 0, "c", 0, 1, (1, 0), {(1, 1): (0, 0), (1, 0): (1, 1)})]
    facts = "grid(3,2).\n" + facts_of(parts)
    assert "hold_prev(1,(1,0),1,1,0)." in facts and "hprev(0,(1,0),1,1,1)." in facts
    for fixed in ({"fixed(0)": True, "fixed(1)": False}, {"fixed(0)": False, "fixed(1)": True}):
        run(UNSAT, Parts(facts, slots=[0], holds=[0, 1], externals=fixed))
    run(SAT, Parts(facts, slots=[0], holds=[0, 1], externals={"fixed(0)": False, "fixed(1)": False}))


class OptimalModels(Parts):
    """Only the models proven optimal reach the test."""

    def solve(self, test: Test) -> None:
        ctl = self.control()
        ctl.configuration.solve.opt_mode = "optN"
        ctl.solve(on_model=lambda m: test.on_model(m) if m.optimality_proven else True,
                  on_finish=test.on_finish)


@ORDERS
def test_soft_collisions_are_minimised(hold_first: bool) -> None:
    # the fixed agent visits (1,0) at t=1 only: stepping there at t=1 costs a collision
    facts = LINE3 + with_hold([(2, 0), (1, 0), (2, 0)],
                              [(0, "a", 0, 2, (1, 0), {(0, 0): (0, 1), (1, 0): (1, 2)})], hold_first)
    solver = OptimalModels(facts, slots=[0], holds=[0], externals={"soft": True}, optimize=True)
    run(And(SAT, Assert(All(), NotA(Contains(hit_atom(hold_first, 1, "(1,0)")))),
            Assert(All(), Contains(at(0, (0, 0), 1)))), solver)
    # a colliding model exists, but is not optimal
    run(Assert(Any(), Contains(hit_atom(hold_first, 1, "(1,0)"))),
        Parts(facts, slots=[0], holds=[0], externals={"soft": True}))
    # without soft the colliding plan is simply excluded
    run(Assert(All(), Contains(at(0, (0, 0), 1))), Parts(facts, slots=[0], holds=[0]))


def test_kept_slot_follows_its_current_plan() -> None:
    facts = "grid(2,2).\n" + with_hold(
        [(0, 0), (0, 1), (1, 1)],
        [(0, "a", 0, 2, (1, 1), {(0, 0): (0, 1), (1, 0): (1, 1), (0, 1): (1, 1), (1, 1): (2, 2)})])
    kept = {at(0, (0, 0), 0), at(0, (0, 1), 1), at(0, (1, 1), 2)}
    solver = Parts(facts, slots=[0], holds=[0], keeps=[(0, 0)],
                   externals={"fixed(0)": False, "current(0,0)": True})
    run(And(Assert(Exact(3), TrueA()),  # kept, or replanned along either route
            Assert(All(), TrueA())), solver)
    run(And(Assert(Exact(1), TrueA()), Assert(All(), Equals(kept))),
        Parts(facts, slots=[0], holds=[0], keeps=[(0, 0)],
              externals={"fixed(0)": False, "current(0,0)": True}, assumptions=[("replan(0)", False)]))


def test_budget_limits_replanned_slots() -> None:
    facts = LINE3 + "member(1,0). member(1,1).\n" + slot_facts(
        [(0, "a", 0, 1, None, {(0, 0): (0, 1), (1, 0): (1, 1)}),
         (1, "b", 0, 1, None, {(2, 0): (0, 1), (1, 0): (1, 1)})])
    solver = Parts(facts, slots=[0, 1], budgets=[(1, 1)], externals={"limit(1,1)": True},
                   assumptions=[("replan(0)", True)])
    run(And(SAT, Assert(All(), NotA(Contains("replan(1)")))), solver)


def test_candidate_as_a_fact_works_like_an_assigned_external() -> None:
    facts = LINE3 + slot_facts(TO_MIDDLE)
    run(UNSAT, Parts(facts + "candidate(0). candidate(1).\n", slots=[0, 1], externals={
        "candidate(0)": True, "candidate(1)": True}))

    class FactsOnly(Parts):
        def control(self) -> clingo.Control:
            self.externals = {}
            return super().control()

    run(UNSAT, FactsOnly(facts + "candidate(0). candidate(1).\n", slots=[0, 1]))
    run(And(SAT, Assert(All(), SupersetOf({at(0, (1, 0), 1)}))),
        FactsOnly(facts + "candidate(0).\n", slots=[0, 1]))


# -- windows against a brute-force time-expanded search ------------------------------

def state_for(text: str) -> Tuple[State, object]:
    inst = load_text(text)
    return State(inst, "absolute"), inst


def window(state: State, agent: Symbol, t0: int, te: int, goal: Optional[Symbol],
           slack: Optional[int]):
    """The window of ``agent`` from t0 to te towards ``goal`` (no corridor)."""
    state.end[agent] = te
    if goal is None:
        state.goal.pop(agent, None)
    else:
        state.goal[agent] = goal
    return state.window(agent, t0, Bound(slack, None))


class Recorder:
    """A stand-in for the Grounder: it records the facts it is asked to ground."""

    def __init__(self) -> None:
        from dmapf.grounding import Stopper

        self.written: List[str] = []
        self.externals: Dict[Symbol, bool] = {}
        self.stopper = Stopper(None)

    def ground(self, facts: str, parts) -> int:
        self.written.extend(facts.splitlines())
        return 0

    def declare(self, sym: Symbol) -> None:
        self.externals[sym] = False

    def set(self, sym: Symbol, value: bool) -> None:
        self.externals[sym] = value

    def release(self, sym: Symbol) -> None:
        self.externals.pop(sym, None)


def window_states(cells) -> Set[Tuple[Symbol, int]]:
    return {(v, t) for v, (lo, hi) in cells.items() for t in range(lo, hi + 1)}


def random_graph_text(rng: random.Random) -> str:
    if rng.random() < 0.7:
        w, h = rng.randint(2, 6), rng.randint(1, 5)
        cells = [(x, y) for y in range(h) for x in range(w)]
        obstacles = [c for c in cells if rng.random() < 0.25]
        free = [c for c in cells if c not in obstacles] or [cells[0]]
        obstacles = [c for c in obstacles if c not in free[:1]]
        return f"grid({w},{h}).\n" + "".join(f"obstacle(({x},{y})).\n" for x, y in obstacles)
    n = rng.randint(2, 8)
    lines = [f"vertex(v{i})." for i in range(n)]
    for i in range(n):
        for j in range(n):
            if i != j and rng.random() < 0.3:
                lines.append(f"edge(v{i},v{j}).")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("seed", range(12))
def test_full_windows_equal_time_expanded_reachability(seed: int) -> None:
    rng = random.Random(seed)
    for _ in range(15):
        graph = random_graph_text(rng)
        base = load_text(graph + "makespan(1).")
        vertices = base.vertices
        start, goal = rng.choice(vertices), rng.choice(vertices)
        text = graph + f"agent(1). start(1,{start}). goal(1,{goal}). makespan(30).\n"
        state, inst = state_for(text)
        agent = inst.agents[0]
        blocked: Set[Symbol] = set()
        if rng.random() < 0.4:
            others = [v for v in vertices if v not in (start, goal)]
            for v in rng.sample(others, min(len(others), rng.randint(1, 2))):
                tb = rng.randint(0, 2)
                state.blocked.append((v, tb))
                blocked.add(v)
            t0 = 2 + rng.randint(0, 2)  # every block is in force by t0
        else:
            t0 = rng.randint(0, 3)
        d = state.distance(start, goal, t0)
        te = t0 + (d if d is not None else rng.randint(0, 3)) + rng.randint(0, 4)
        for with_goal in (True, False):
            g = goal if with_goal else None
            cells = window(state, agent, t0, te, g, None)
            brute = time_expanded(inst, start, g, t0, te, blocked)
            if cells is None:
                assert with_goal and not brute, (text, t0, te)
            else:
                assert window_states(cells) == brute, (text, t0, te, g, blocked)


@pytest.mark.parametrize("seed", range(6))
def test_slack_windows_are_the_bounded_detours(seed: int) -> None:
    """With slack k: arrive for good by shortest+k, after that only the goal."""
    rng = random.Random(100 + seed)
    for _ in range(15):
        graph = random_graph_text(rng)
        vertices = load_text(graph + "makespan(1).").vertices
        start, goal = rng.choice(vertices), rng.choice(vertices)
        text = graph + f"agent(1). start(1,{start}). goal(1,{goal}). makespan(30).\n"
        slack = rng.randint(0, 3)
        state, inst = state_for(text)
        agent = inst.agents[0]
        d = inst.distances_to(goal).get(start)
        if d is None:
            continue
        t0 = rng.randint(0, 3)
        te = t0 + d + rng.randint(0, 5)
        cells = window(state, agent, t0, te, goal, slack)
        deadline = min(te, t0 + d + slack)
        brute = time_expanded(inst, start, goal, t0, deadline)
        brute |= {(goal, t) for t in range(deadline, te + 1)}
        assert window_states(cells) == brute, (text, t0, te, slack)


def test_the_last_bounded_rung_holds_every_narrower_window(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two lanes, rows 0 and 6, joined at both ends; agent 2 parks for good
    in the middle of row 0.  Agent 1's corridor follows the way around it
    (16 steps longer); while that way is longer than the slack the straight
    lane is in the window too, so slack 16 (corridor 4) loses the straight
    lane that slack 4 held.  The ``both lanes`` rung after 128 holds every
    narrower window again, and only ``full`` comes after it."""
    import dmapf.state

    monkeypatch.setattr(dmapf.state, "CORRIDOR_FROM", 0)
    walls = " ".join(f"obstacle(({x},{y}))." for x in range(1, 19) for y in range(1, 6))
    text = (f"grid(20,7). {walls} makespan(60). agent(1..2).\n"
            "start(1,(1,0)). goal(1,(18,0)). start(2,(9,0)). goal(2,(9,0)).\n")
    state, inst = state_for(text)
    a1, a2 = inst.agents
    state.end[a1] = state.end[a2] = 60
    state.plan[a2] = {t: V(9, 0) for t in range(61)}
    rungs = [Bound(4, 2)]
    while not rungs[-1].full:
        rungs.append(rungs[-1].grow())
    assert [str(b) for b in rungs] == ["4/corridor 2", "8/corridor 3", "16/corridor 4", "32/corridor 5",
                                       "64/corridor 6", "128/corridor 7", "128/corridor 7, both lanes", "full"]
    assert all(later.covers(earlier) and not earlier.covers(later)
               for earlier, later in zip(rungs[4:], rungs[5:]))
    states = [window_states(state.window(a1, 0, b)) for b in rungs]
    assert (V(9, 0), 8) in states[0] and (V(9, 0), 8) not in states[2]  # the straight lane lost
    last = states[-2]
    for narrower in states[:-2]:
        assert narrower <= last, sorted(narrower - last)[:3]


def test_a_window_grows_at_once_to_wait_for_a_plan_that_passes_its_goal() -> None:
    """Agent 2's goal lies on agent 1's way, which passes it at t=14: agent 2
    (shortest arrival t=3) must wait 12 steps, so its bound grows at once to
    the first rung whose slack holds that wait, never beyond ``128/corridor 7``."""
    text = ("grid(20,1). makespan(30). agent(1..2).\n"
            "start(1,(0,0)). goal(1,(19,0)). start(2,(2,0)). goal(2,(5,0)).\n")
    state, inst = state_for(text)
    a1, a2 = inst.agents
    state.end[a1] = state.end[a2] = 30
    # agent 1 reaches (5,0) at t=5, waits there until t=14, then goes on to (19,0)
    state.plan[a1] = {t: V(min(t, 5) if t <= 14 else min(t - 9, 19), 0) for t in range(31)}
    assert state.goal_wait(a2, 0) == 12 and state.goal_wait(a1, 0) == 0
    assert state.goal_wait(a2, 15) == 0  # nobody passes the goal from t=15 on
    assert Bound(4, 2).grow_to(12) == Bound(16, 4)
    assert Bound(4, 2).grow_to(0) == Bound(4, 2).grow() == Bound(8, 3)
    assert Bound(8, 3).grow_to(75) == Bound(128, 7)
    assert Bound(64, 6).grow_to(500) == Bound(128, 7)
    assert Bound(128, 7).grow_to(500) == Bound(128, 7, True)
    assert Bound(128, 7, True).grow_to(500).full


@pytest.mark.parametrize("hold_first", [True, False], ids=["hold-then-slot", "slot-then-hold"])
def test_chain_facts_match_what_control_writes(hold_first: bool) -> None:
    """The hand-written chain facts above are the ones control.py writes."""
    text = ("grid(3,3). makespan(4). agent(1..3).\n"
            "start(1,(0,1)). goal(1,(2,1)). start(2,(1,0)). goal(2,(1,2)). start(3,(2,2)). goal(3,(0,0)).\n")
    state, inst = state_for(text)
    recorder = Recorder()
    parts_of = PartsRegistry(recorder, state, vanish=False)  # type: ignore[arg-type]
    written = recorder.written
    for a in inst.agents:
        state.end[a] = 4
    a1, a2, a3 = inst.agents
    hold_cells = {0: V(0, 1), 1: V(1, 1), 2: V(2, 1), 3: V(2, 1), 4: V(2, 1)}
    order = ["hold", "slot2", "slot3"] if hold_first else ["slot2", "hold", "slot3"]
    parts: List[Part] = []
    for what in order:
        if what == "hold":
            parts_of.commit(a1, 0, hold_cells)
            parts.append(("hold", 0, [cell(hold_cells[t]) for t in range(5)]))
        else:
            agent = a2 if what == "slot2" else a3
            p = parts_of.slot(agent, 0, Bound(None, None))
            cells = {cell(v): iv for v, iv in parts_of.slots[p].cells.items()}
            parts.append(("slot", p, str(agent), 0, 4, cell(inst.goal[agent]), cells))
    chains = ("prev(", "xprev(", "hprev(", "hxprev(", "hold_prev(", "hold_xprev(", "hold_sprev(", "hold_sxprev(")
    ours = {line for line in chain_facts(parts).splitlines() if line}
    theirs = {line for line in written if line.startswith(chains)}
    assert ours == theirs, (sorted(ours - theirs), sorted(theirs - ours))
    assert any(l.startswith("prev(") for l in ours) and any(l.startswith(("hprev(", "hold_sprev(")) for l in ours)


def V(x: int, y: int) -> Symbol:
    return Function("", [Number(x), Number(y)])


def cell(v: Symbol) -> Tuple[int, int]:
    return (v.arguments[0].number, v.arguments[1].number)


def test_a_wider_slot_replaces_the_agents_earlier_one() -> None:
    """A solve call replans an agent in one slot, and windows only grow within
    an event: the agent's earlier slot from the same time is released (false
    for good) and leaves the chains, so the new one does not link to it; the
    other agents' slots stay, and link as before."""
    text = ("grid(4,1). makespan(6). agent(1..2).\n"
            "start(1,(0,0)). goal(1,(3,0)). start(2,(3,0)). goal(2,(0,0)).\n")
    state, inst = state_for(text)
    recorder = Recorder()
    parts_of = PartsRegistry(recorder, state, vanish=False)  # type: ignore[arg-type]
    a1, a2 = inst.agents
    narrow = parts_of.slot(a1, 0, Bound(4, 2))
    other = parts_of.slot(a2, 0, Bound(4, 2))
    before = len(recorder.written)
    wide = parts_of.slot(a1, 0, Bound(8, 3))
    assert wide not in (narrow, other)
    assert Function("candidate", [Number(narrow)]) not in recorder.externals  # released
    assert Function("candidate", [Number(other)]) in recorder.externals
    links = [line for line in recorder.written[before:] if line.startswith(("prev(", "xprev("))]
    assert links and all(line.rstrip(").").rsplit(",", 1)[1] == str(other) for line in links), links
    assert parts_of.slot(a1, 0, Bound(4, 2)) not in (narrow, wide)  # asked again: grounded anew


# -- symbols that outlive the Control ---------------------------------------------

def _body_conditions(path: str) -> List[str]:
    """The body conditions (``L : C`` in a rule body) of the parts grounded per
    slot or plan version, as ``file:line`` texts."""
    found: List[str] = []
    part = ["base"]

    def visit(stm: clingo.ast.AST) -> None:
        if stm.ast_type == clingo.ast.ASTType.Program:
            part[0] = stm.name
        elif stm.ast_type == clingo.ast.ASTType.Rule and part[0] in ("slot", "hold", "keep"):
            found.extend(f"{path}:{lit.location.begin.line}" for lit in stm.body
                         if lit.ast_type == clingo.ast.ASTType.ConditionalLiteral)

    clingo.ast.parse_files([path], visit)
    return found


def test_parts_grounded_per_agent_have_no_body_conditions() -> None:
    # gringo names every instance of a body condition by a symbol, and clingo
    # keeps every symbol until the process ends (potassco/clingo#203): in the
    # move constraint, those names were half the memory a stream never got back
    assert [where for path in ENCODINGS for where in _body_conditions(path)] == []


def test_the_check_finds_a_body_condition(tmp_path) -> None:
    bad = tmp_path / "bad.lp"
    bad.write_text("#program slot(p).\n:- at(p,V,T), not at(p,U,T-1) : adj(U,V).\n")
    assert _body_conditions(str(bad)) == [f"{bad}:2"]
