"""Grounding bookkeeping: slots, plan versions and the links between them.

A *slot* (``slot(p)`` of agent.lp) replans one agent from one event time;
a *plan version* (``hold(j)``) is one plan as facts, switched by the
external ``fixed(j)``.  :class:`Parts` grounds each lazily and at most once,
writes their chain links (:mod:`dmapf.chains`), and sets the externals that
make a solve call replan exactly the conflict set:

* ``candidate(P)``: slot P takes part (the paper's conflictSet);
* ``fixed(J)``: plan version J is kept (the paper's nonConflictSet);
* ``current(P,J)``: slot P, when not replanned, follows version J;
* ``limit(R,K)``, ``query(T)``: free externals, decided by assumptions
  (:class:`FreeExternals`).

Times inside the Control count from its *epoch* (the time of the rebuild
that made it): every time written is ``t - epoch`` and every time read is
shifted back.  clingo interns every symbol for the life of the process, so
without the shift each rebuild of a long stream would intern ``at(P,V,T)``
and its kin afresh for ever later times (measured in-process on the online
warehouse stream, 900 arrivals: peak RSS 1,621 MB without it, 1,347 MB with
it; what still grows are the new slots' own symbols).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, Iterable, List, Optional, Set, Tuple, Union

from clingo.symbol import Function, Number, Symbol, SymbolType, parse_term

from . import chains
from .grounding import Grounder, Outcome
from .state import Bound, Cells, State, Window, stays

if TYPE_CHECKING:  # a rebuilt Control in a child process (dmapf.worker imports no part of this)
    from .worker import ControlProcess

Agent = Symbol


@dataclass
class Slot:
    """One grounded planning part: ``agent`` replanned from ``t0``."""

    id: int
    agent: Agent
    t0: int
    cells: Window
    positions: int


def ext(name: str, *args: int) -> Symbol:
    """The external ``name(args)``."""
    return Function(name, [Number(a) for a in args])


class Parts:
    """The slots and plan versions grounded in one :class:`Grounder`."""

    def __init__(self, grounder: Union[Grounder, "ControlProcess"], state: State, vanish: bool,
                 epoch: int = 0) -> None:
        self.g = grounder
        #: time 0 of the Control (see the module docstring)
        self.epoch = epoch
        self.state = state
        self.vanish = vanish
        self.slots: List[Slot] = []
        self._slot_cache: Dict[Tuple, int] = {}
        #: plan version id -> (agent, cells)
        self.holds: List[Tuple[Agent, Cells]] = []
        #: the version each agent follows
        self.version: Dict[Agent, int] = {}
        #: the version each agent followed when the current event began, if it
        #: has a newer one since (step 3c links such a slot to it: ``--keep current``)
        self.origin: Dict[Agent, int] = {}
        self.slot_chains = chains.Chains()
        self.hold_chains = chains.Chains()
        self.keeps: Set[Tuple[int, int]] = set()
        self._released_keeps: Set[Tuple[int, int]] = set()
        #: step 3a's subset-size and plain MAPF's horizon assumptions
        self.free = FreeExternals(grounder, epoch)
        #: the current event time: chain entries before it are never joined again
        self.now = epoch
        self._str: Dict[Symbol, str] = {}
        self._vertex: Dict[str, Symbol] = {}
        #: positions of released slots and cells of dropped plan versions: what
        #: every later solve call still carries (clasp never frees variables)
        self.dead = 0

    def s(self, sym: Symbol) -> str:
        """``str(sym)``, cached (vertex terms are printed many times)."""
        text = self._str.get(sym)
        if text is None:
            text = self._str[sym] = str(sym)
        return text

    @property
    def live(self) -> int:
        """Cells of the plan versions agents follow (what a rebuild grounds again)."""
        return sum(len(self.holds[j][1]) for j in self.version.values())

    @property
    def size(self) -> int:
        """Slots and plan versions grounded so far."""
        return len(self.slots) + len(self.holds)

    # -- slots ---------------------------------------------------------------
    def slot(self, agent: Agent, t0: int, bound: Bound) -> Optional[int]:
        """The slot replanning ``agent`` from ``t0`` (grounded on first use).

        A joiner that waits at the entrance is planned from its entry time.
        """
        state = self.state
        t0 = max(t0, state.entry.get(agent, t0))
        key = (agent, t0, state.end[agent], state.goal.get(agent), bound, len(state.blocked_at(t0)),
               state.held.get(agent))
        cached = self._slot_cache.get(key)
        if cached is not None and _fits(self.slots[cached], state, agent, t0):
            return cached
        held = state.held.get(agent, t0)
        cells = state.window(agent, max(t0, held), bound)
        if cells is None:
            return None
        if held > t0:  # a delay holds it where it stands through `held`: only there until then
            v = state.plan[agent][held]
            cells[v] = (t0, cells[v][1])
        p = len(self.slots)
        slot = Slot(p, agent, t0, cells, sum(hi - lo + 1 for lo, hi in cells.values()))
        self._supersede(agent, t0)
        self.slots.append(slot)
        self._slot_cache[key] = p
        self.g.ground(self._slot_facts(p, agent, t0, cells), [("slot", [Number(p)])])
        self.g.declare(ext("candidate", p))
        self.g.declare(ext("penalize", p))
        return p

    def _supersede(self, agent: Agent, t0: int) -> None:
        """Release the agent's earlier slots from ``t0``: a new one replaces them.

        A solve call replans an agent in one slot at most, and within an
        event its window only grows (a step that asks for a narrower slot
        again, as ``settle`` does, gets it grounded anew), so the earlier
        slot is not needed.  Released, it leaves the chains, and later slots
        do not link to it (measured on the warehouse with 100 agents: 72% of
        the chain links of slots went to such slots).
        """
        old = {p for p in self._slot_cache.values() if self.slots[p].agent == agent and self.slots[p].t0 == t0}
        self._release_slots([self.slots[p] for p in old])
        self._slot_cache = {k: p for k, p in self._slot_cache.items() if p not in old}

    def _release_slots(self, slots: List[Slot]) -> None:
        """Release the slots' externals (and their links to plan versions) for good."""
        ids = {slot.id for slot in slots}
        for slot in slots:
            if ext("candidate", slot.id) in self.g.externals:
                self.dead += slot.positions
            self.g.release(ext("candidate", slot.id))
            self.slot_chains.gone.add(slot.id)
            self.g.release(ext("penalize", slot.id))
        for p, j in [k for k in self.keeps if k[0] in ids]:  # one pass over the links
            self.g.release(ext("current", p, j))
            self.keeps.discard((p, j))
            self._released_keeps.add((p, j))

    def _slot_facts(self, p: int, agent: Agent, t0: int, cells: Window) -> str:
        """The facts of slot ``p`` (agent.lp's input) with its chain links, in Control time."""
        s, e, goal = self.s, self.epoch, self.state.goal.get(agent)
        t0, te = t0 - e, self.state.end[agent] - e
        lines = [f"slot({p},{s(agent)},{t0},{te})."]
        if goal is not None:
            lines.append(f"slot_goal({p},{s(goal)}).")
            if self.vanish:
                lines.append(f"vanish({p}).")
        # a slot may start after the event time (a joiner waiting to enter):
        # the chains keep what earlier slots of this event may still join
        since, larger = min(t0, self.now - e), self.state.inst.larger_successors
        for v, (lo, hi) in cells.items():
            sv = s(v)
            lines.append(f"reach({p},{sv},{lo - e},{hi - e}).")
            chains.vertex_links(lines, p, sv, lo - e, hi - e, self.slot_chains, self.hold_chains,
                                chains.SLOT_LINKS, since)
            # its crossings, by the edges' smaller end: only where the other end is in the window then
            ends = [(cells[w][0] - e, cells[w][1] - e) for w in larger(v) if w in cells]
            for a, b in chains.crossing_steps(lo - e, hi - e, ends, t0, te):
                chains.cross_links(lines, p, sv, a, b, self.slot_chains, self.hold_chains, chains.SLOT_LINKS, since)
        return "\n".join(lines)

    # -- plan versions -----------------------------------------------------------
    def _hold_facts(self, agent: Agent, cells: Cells) -> Tuple[int, str]:
        """A new plan version of ``agent`` with the given cells: its id and its
        facts with their chain links (grounded by the caller)."""
        j = len(self.holds)
        self.holds.append((agent, cells))
        s, e = self.s, self.epoch
        lines = [f"hold({j},{s(v)},{t - e})." for t, v in sorted(cells.items())]
        if cells:
            first, last = min(cells) - e, max(cells) - e
            for v, lo, hi in stays(cells):
                chains.links(lines, j, s(v), lo - e, hi - e, first, last, self.hold_chains, self.slot_chains,
                             chains.HOLD_LINKS, min(first, self.now - e))
        return j, "\n".join(lines)

    def _new_hold(self, agent: Agent, cells: Cells) -> int:
        """Ground a plan version of ``agent`` with the given cells."""
        j, facts = self._hold_facts(agent, cells)
        self.g.ground(facts, [("hold", [Number(j)])])
        self.g.declare(ext("fixed", j))
        return j

    def restore(self, plans: Dict[Agent, Cells]) -> None:
        """The plans of a rebuilt Control, each a new fixed plan version, all
        grounded in one call (a call per version cost about twice as much)."""
        made = [(agent, *self._hold_facts(agent, cells)) for agent, cells in plans.items() if cells]
        if not made:
            return
        self.g.ground("\n".join(facts for _, _, facts in made), [("hold", [Number(j)]) for _, j, _ in made])
        for agent, j, _ in made:
            self.g.declare(ext("fixed", j))
            self.version[agent] = j
            self.g.set(ext("fixed", j), True)

    def commit(self, agent: Agent, t0: int, cells: Cells, fixed: bool = True) -> None:
        """Make ``cells`` (times >= t0) the agent's plan, as a new version.

        An unchanged plan keeps its version, so nothing is grounded for it.
        """
        state = self.state
        old = self.version.get(agent)
        plan = {t: v for t, v in state.plan.get(agent, {}).items() if t < t0}
        plan.update(cells)
        state.plan[agent] = plan
        future = {t: v for t, v in plan.items() if t >= t0}
        if old is not None and future == {t: v for t, v in self.holds[old][1].items() if t >= t0}:
            self.g.set(ext("fixed", old), fixed)
            return
        j = self._new_hold(agent, future)
        if old is not None:
            self.origin.setdefault(agent, old)
        self.drop_version(agent)
        self.version[agent] = j
        self.g.set(ext("fixed", j), fixed)

    def drop_version(self, agent: Agent) -> None:
        """The agent follows no plan version any more (it left, or stopped)."""
        if agent in self.version:
            j = self.version.pop(agent)
            self.dead += len(self.holds[j][1])
            self.g.release(ext("fixed", j))
            self.hold_chains.gone.add(j)

    # -- links ---------------------------------------------------------------------
    def _keep(self, p: int, j: int) -> Symbol:
        """Link slot ``p`` to plan version ``j`` (ground the link once)."""
        if (p, j) not in self.keeps and (p, j) not in self._released_keeps:
            self.g.ground("", [("keep", [Number(p), Number(j)])])
            self.keeps.add((p, j))
            self.g.declare(ext("current", p, j))
        return ext("current", p, j)

    # -- one solve call's set-up and its reading ---------------------------------
    def activate(self, slots: Dict[Agent, int], nc: Iterable[Agent], origin: bool = False) -> None:
        """Make exactly ``slots`` candidates and the plans of ``nc`` fixed.

        A slot that is not replanned follows its agent's current plan version,
        or with ``origin`` the version it followed when the event began.
        """
        active = set(slots.values())
        for p in range(len(self.slots)):
            sym = ext("candidate", p)
            if sym in self.g.externals:
                self.g.set(sym, p in active)
        fixed_versions = {self.version[a] for a in nc if a in self.version}
        for j in self.version.values():
            self.g.set(ext("fixed", j), j in fixed_versions)
        follow = self.origin if origin else {}
        links = {(p, follow.get(a, self.version[a])) for a, p in slots.items() if a in self.version}
        for p, j in list(self.keeps):
            if (p, j) not in links:
                self.g.set(ext("current", p, j), False)
        for p, j in links:
            self.g.set(self._keep(p, j), True)

    def extract(self, outcome: Outcome, slots: Dict[Agent, int]) -> Dict[Agent, Cells]:
        """The plan of every slot's agent in a model."""
        by_slot = {p: a for a, p in slots.items()}
        plans: Dict[Agent, Cells] = {a: {} for a in slots}
        atoms = outcome.atoms or [None] * len(outcome.texts)  # a Control in another process: text only
        for sym, text in zip(atoms, outcome.texts):
            if text.startswith("at("):  # at(P,V,T): P and T from the text, V from the atom
                p, rest = text[3:-1].split(",", 1)
                v, t = rest.rsplit(",", 1)
                agent = by_slot.get(int(p))
                if agent is not None:
                    # V from the atom where there is one, not from a dict by
                    # its text: plans that shared those Symbol objects peaked
                    # 160 MB higher on warehouse 100 (measured; why is not understood)
                    plans[agent][int(t) + self.epoch] = self.vertex(v) if sym is None else sym.arguments[1]
        return plans

    def vertex(self, text: str) -> Symbol:
        """The vertex whose text is ``text`` (models of a Control in another process)."""
        if not self._vertex:
            self._vertex = {str(v): v for v in self.state.inst.vertices}
        return self._vertex[text]

    def hits(self, outcome: Outcome, slots: Dict[Agent, int]) -> Tuple[Set[Agent], Set[Agent]]:
        """The model's own collisions (step 3c): the slots' agents that collide
        with fixed plans, and the agents whose fixed plans they hit.

        ``hit(P,X,T)`` names a slot and ``hit_h(J,X,T)`` a plan version, with
        the place X (a vertex, or ``swap(U,V)`` for a crossing) where they
        collide; whichever part was grounded later derives it.  The other
        side of each collision is the part that occupies that place then:
        a fixed version's facts, or the slot's own atoms in the model.
        """
        by_slot = {p: a for a, p in slots.items()}
        places: Set[Tuple[Symbol, int]] = set()
        collided: Set[Agent] = set()
        struck: Set[Agent] = set()
        for text in outcome.texts:
            if text.startswith("hit"):
                sym = parse_term(text)  # a collision is rare: its symbol costs nothing
            if text.startswith("hit("):
                collided.add(by_slot[sym.arguments[0].number])
                places.add((sym.arguments[1], sym.arguments[2].number + self.epoch))
            elif text.startswith("hit_h("):
                struck.add(self.holds[sym.arguments[0].number][0])
                places.add((sym.arguments[1], sym.arguments[2].number + self.epoch))
        if places:
            plans = self.extract(outcome, slots)
            for agent, cells in plans.items():
                if any(_occupies(cells, x, t) for x, t in places):
                    collided.add(agent)
            for agent, j in self.version.items():
                if self.g.externals.get(ext("fixed", j)) and agent not in slots and \
                        any(_occupies(self.holds[j][1], x, t) for x, t in places):
                    struck.add(agent)
        return collided, struck

    def release_event(self, t: int) -> None:
        """Release what the event at ``t`` needed and no later one will.

        Released externals are false for good, so clasp can simplify their
        rules away; an external that is merely false stays frozen, and every
        later solve call would carry the dead slot (measured: step 1 of the
        50th agent on the warehouse took 1.2 s instead of 0.15 s).  A slot
        from ``t`` is not reused afterwards: a later replan from the same
        time (the next batch of the initial team) grounds a new one.
        """
        # (released once, for good)
        self._release_slots([slot for slot in self.slots if slot.t0 <= t and slot.id not in self.slot_chains.gone])
        self._slot_cache = {k: p for k, p in self._slot_cache.items() if self.slots[p].t0 > t}
        self.origin = {}


class FreeExternals:
    """The externals that assumptions decide, grounded once each: step 3a's
    ``limit(R,K)`` (at most K of round R's slots replanned, strategy.lp's
    ``budget(r,k)``) and plain MAPF's ``query(T)`` (every agent at its goal
    by T, ``check(t)``)."""

    def __init__(self, grounder: Union[Grounder, "ControlProcess"], epoch: int) -> None:
        self.g = grounder
        self.epoch = epoch
        self.rounds = 0
        self._checks: Set[int] = set()
        self._budgets: Set[Tuple[int, int]] = set()

    def budget(self, slots: Iterable[int]) -> int:
        """A new round of step 3a over ``slots``: its ``member/2`` facts; the round."""
        self.rounds += 1
        self.g.ground("\n".join(f"member({self.rounds},{p})." for p in slots), [])
        return self.rounds

    def release_round(self, r: int) -> None:
        """Release the subset-size assumptions of round ``r`` (step 3a is over)."""
        for rr, k in [b for b in self._budgets if b[0] == r]:
            self.g.release(ext("limit", rr, k))
            self._budgets.discard((rr, k))

    def release_queries(self) -> None:
        """Release the horizon assumptions (plain MAPF is over)."""
        for h in self._checks:
            self.g.release(ext("query", h))
        self._checks = set()

    def limit(self, r: int, k: int) -> Symbol:
        """The assumption ``limit(r,k)``: at most k of round r replanned."""
        if (r, k) not in self._budgets:
            self.g.ground("", [("budget", [Number(r), Number(k)])])
            self._budgets.add((r, k))
            self.g.declare(ext("limit", r, k))
            self.g.free(ext("limit", r, k))
        return ext("limit", r, k)

    def query(self, h: int) -> Symbol:
        """The assumption ``query(h)`` of ``check(h)``, grounded once (``h`` a run time; the part
        is grounded at ``h - epoch``, in Control time)."""
        h -= self.epoch
        if h not in self._checks:
            self.g.ground("", [("check", [Number(h)])])
            self._checks.add(h)
            self.g.declare(ext("query", h))
            self.g.free(ext("query", h))
        return ext("query", h)


def _fits(slot: Slot, state: State, agent: Agent, t0: int) -> bool:
    """Whether the agent's current plan (and its plan in ``State.also``) lies
    inside a cached slot's window."""
    te = state.end[agent]
    plans = (state.plan.get(agent, {}), state.also.get(agent, {}))
    return all(v in slot.cells and slot.cells[v][0] <= t <= slot.cells[v][1]
               for plan in plans for t, v in plan.items() if t0 <= t <= te)


def _occupies(cells: Cells, place: Symbol, t: int) -> bool:
    """Whether a plan is at vertex ``place`` at ``t``, or crosses edge ``swap(U,V)`` at ``t``."""
    if place.type == SymbolType.Function and place.name == "swap" and len(place.arguments) == 2:
        u, v = place.arguments
        return (cells.get(t - 1), cells.get(t)) in ((u, v), (v, u))
    return cells.get(t) == place
