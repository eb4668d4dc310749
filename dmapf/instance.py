"""The instance model: reading instance files and the graph they describe.

An instance file holds only facts (with intervals and pooling) and
``#program base.``; see the README's *Instance contract*.  This module reads
such files into an :class:`Instance` in plain Python, so that the validator
and the checks never depend on the encodings.
"""
from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence, Set, Tuple

import clingo
from clingo import ast
from clingo.symbol import Function, Number, Symbol

from .result import ResultSyntaxError, decode

#: exit code for invalid input (BSD ``EX_DATAERR``)
EXIT_INVALID = 65

#: bounds checked before anything is expanded (README "Instance contract")
MAX_CELLS = 1_048_576
MAX_MAKESPAN = 100_000
#: clingo's integers are 32-bit: a larger literal would silently wrap
_BIG_INT = re.compile(r"(?<![A-Za-z0-9_'])-?[0-9]{10,}")

#: the predicates an instance may contain, with their arities
SIGNATURES: Dict[str, int] = {
    "vertex": 1, "edge": 2, "grid": 2, "obstacle": 1,
    "agent": 1, "start": 2, "goal": 2, "makespan": 1,
    "path": 3, "join": 2, "leave": 2, "block": 2, "retarget": 3,
    "delay": 3, "position": 3,
}

Vertex = Symbol
Agent = Symbol


class InputError(Exception):
    """Invalid input; ``str(error)`` names the offending fact."""


@dataclass
class Instance:
    """A D-MAPF instance: graph, agents, existing plans and events."""

    vertices: List[Vertex] = field(default_factory=list)
    adj: Dict[Vertex, List[Vertex]] = field(default_factory=dict)
    agents: List[Agent] = field(default_factory=list)
    start: Dict[Agent, Vertex] = field(default_factory=dict)
    goal: Dict[Agent, Vertex] = field(default_factory=dict)
    makespan: Optional[int] = None
    paths: Dict[Agent, Dict[int, Vertex]] = field(default_factory=dict)
    joins: Dict[Agent, int] = field(default_factory=dict)
    leaves: Dict[Agent, int] = field(default_factory=dict)
    blocks: List[Tuple[Vertex, int]] = field(default_factory=list)
    retargets: List[Tuple[Agent, Vertex, int]] = field(default_factory=list)
    #: ``delay(A,T,D)``: A stays where it is at T for D more steps
    delays: List[Tuple[Agent, int, int]] = field(default_factory=list)
    #: ``position(A,V,T)``: A is really at V at T
    positions: List[Tuple[Agent, Vertex, int]] = field(default_factory=list)
    grid: Optional[Tuple[int, int]] = None
    obstacles: Set[Vertex] = field(default_factory=set)
    #: the first vertex/1 or edge/2 fact (a grid/2 instance may have none)
    graph_fact: Optional[Symbol] = None
    sha256: str = ""
    #: every fact as read, with the file and line it came from (if known)
    origin: Dict[Symbol, str] = field(default_factory=dict)
    #: start/goal/path facts that were given more than once per key
    duplicates: List[Symbol] = field(default_factory=list)

    # -- graph -----------------------------------------------------------
    def graph(self) -> "Graph":
        """The graph with integer vertex indices (cached), for fast searches."""
        cached = getattr(self, "_graph", None)
        if cached is None:
            cached = Graph.of(self.vertices, self.adj)
            object.__setattr__(self, "_graph", cached)
        return cached

    def distances(self, source: Vertex, blocked: Iterable[Vertex] = ()) -> Dict[Vertex, int]:
        """Breadth-first distances from ``source`` (edges are followed forward)."""
        return self.graph().distances(source, blocked, backward=False)

    def distances_to(self, target: Vertex, blocked: Iterable[Vertex] = ()) -> Dict[Vertex, int]:
        """Breadth-first distances *to* ``target`` (edges followed backward)."""
        return self.graph().distances(target, blocked, backward=True)

    def radj(self) -> Dict[Vertex, List[Vertex]]:
        """The reversed adjacency (cached)."""
        g = self.graph()
        return {v: [g.verts[j] for j in g.pred[i]] for i, v in enumerate(g.verts)}

    def larger_successors(self, v: Vertex) -> List[Vertex]:
        """The successors W of ``v`` with v < W in clingo's term order: the edges
        {v,W} that encodings/conflict.lp files under ``v`` (``adj(U,V), U < V``; cached)."""
        table = getattr(self, "_larger", None)
        if table is None:
            table = {}
            object.__setattr__(self, "_larger", table)
        up = table.get(v)
        if up is None:
            up = table[v] = [w for w in self.adj.get(v, ()) if v < w]
        return up

    def has_edge(self, u: Vertex, v: Vertex) -> bool:
        """Whether ``u -> v`` is an edge."""
        edges = getattr(self, "_edges", None)
        if edges is None:
            edges = {(a, b) for a, succ in self.adj.items() for b in succ}
            object.__setattr__(self, "_edges", edges)
        return (u, v) in edges

    def where(self, fact: Symbol) -> str:
        """``file:line`` of a fact, or ``''``."""
        return self.origin.get(fact, "")

    def join_time(self, agent: Agent) -> int:
        """The time an agent appears (0 unless it has ``join/2``)."""
        return self.joins.get(agent, 0)


def bfs(succ: Sequence[Sequence[int]], source: int, blocked: Optional[Set[int]] = None) -> List[int]:
    """Unit-cost breadth-first search over integer vertices: distances, -1 where
    unreachable.  ``blocked`` vertices are never entered (the source may be one)."""
    dist = [-1] * len(succ)
    dist[source] = 0
    frontier = [source]
    d = 0
    while frontier:
        d += 1
        nxt = []
        for u in frontier:
            for v in succ[u]:
                if dist[v] < 0 and (blocked is None or v not in blocked):
                    dist[v] = d
                    nxt.append(v)
        frontier = nxt
    return dist


@dataclass
class Graph:
    """A graph over integer vertex indices: ``verts[i]``, successors and predecessors."""

    verts: List[Vertex]
    index: Dict[Vertex, int]
    succ: List[List[int]]
    pred: List[List[int]]
    #: ``(x, y)`` of each grid vertex ``(X,Y)``, else ``None``
    coords: List[Optional[Tuple[int, int]]]
    #: the vertex at each ``(x, y)``, when every vertex is a grid cell
    where: Optional[Dict[Tuple[int, int], int]] = None

    @staticmethod
    def of(vertices: Sequence[Vertex], adj: Dict[Vertex, List[Vertex]]) -> "Graph":
        """Index a vertex list and its adjacency."""
        verts = list(vertices)
        index = {v: i for i, v in enumerate(verts)}
        succ: List[List[int]] = [[index[w] for w in adj.get(v, ()) if w in index] for v in verts]
        pred: List[List[int]] = [[] for _ in verts]
        for i, out in enumerate(succ):
            for j in out:
                pred[j].append(i)
        coords = [(v.arguments[0].number, v.arguments[1].number)
                  if v.type == clingo.SymbolType.Function and v.name == "" and len(v.arguments) == 2
                  and all(a.type == clingo.SymbolType.Number for a in v.arguments) else None for v in verts]
        where = {c: i for i, c in enumerate(coords)} if all(c is not None for c in coords) else None
        return Graph(verts, index, succ, pred, coords, where)

    def distances(self, source: Vertex, blocked: Iterable[Vertex] = (), backward: bool = False) -> Dict[Vertex, int]:
        """BFS distances from (``backward``: to) ``source``, avoiding ``blocked``, by vertex."""
        if source not in self.index:
            return {}
        stop = {self.index[v] for v in blocked if v in self.index}
        if self.index[source] in stop:
            return {}
        dist = bfs(self.pred if backward else self.succ, self.index[source], stop)
        return {self.verts[i]: d for i, d in enumerate(dist) if d >= 0}


def xy(x: int, y: int) -> Symbol:
    """The vertex term ``(X,Y)``."""
    return Function("", [Number(x), Number(y)])


# -- reading files ---------------------------------------------------------

#: a string literal (kept, emptied), a block comment or a line comment (removed)
_LEXEMES = re.compile(r'"(?:[^"\\\n]|\\.)*"|%\*.*?\*%|%[^\n]*', re.S)


def without_comments(text: str) -> str:
    """``text`` without comments and with every string emptied (newlines kept), so
    that a ``%`` inside a string hides nothing and a ``#include`` is found."""
    def blank(m: "re.Match[str]") -> str:
        return '""' if m.group().startswith('"') else "\n" * m.group().count("\n")
    return _LEXEMES.sub(blank, text)


def _check_statements(texts: Sequence[Tuple[str, str]]) -> Tuple[Dict[Symbol, str], List[ast.AST]]:
    """Refuse everything that is not a fact; return each fact's ``file:line``
    and the parsed statements (each text is parsed once, here)."""
    errors: List[str] = []
    lines: Dict[Symbol, str] = {}
    statements: List[ast.AST] = []

    def visit(name: str, stm: ast.AST) -> None:
        here = f"{name}:{stm.location.begin.line}"
        if getattr(ast.ASTType, "Comment", None) is not None and stm.ast_type == ast.ASTType.Comment:
            return
        if stm.ast_type == ast.ASTType.Program:
            if stm.name != "base" or stm.parameters:
                errors.append(f"{here}: only '#program base.' is allowed in an instance, not '{stm}'")
            return
        if stm.ast_type != ast.ASTType.Rule:
            kind = str(stm).split("(")[0].split()[0] if str(stm) else stm.ast_type.name
            errors.append(f"{here}: an instance may contain only facts, not '{kind}' ('{str(stm)[:60]}')")
            return
        problem = _fact_problem(stm, here, lines)
        if problem:
            errors.append(problem)
        else:
            statements.append(stm)

    for name, text in texts:
        # the parser would open included files itself: refuse them first
        code = without_comments(text)
        found = re.search(r"#include\b", code)
        if found:
            line = code.count("\n", 0, found.start()) + 1
            errors.append(f"{name}:{line}: an instance may contain only facts, not '#include'")
            continue
        big = next((m for m in _BIG_INT.finditer(code) if not -2 ** 31 <= int(m.group()) < 2 ** 31), None)
        if big:
            line = code.count("\n", 0, big.start()) + 1
            errors.append(f"{name}:{line}: the integer {big.group()} does not fit clingo's 32-bit integers")
            continue
        messages: List[str] = []
        try:
            ast.parse_string(text, lambda stm, name=name: visit(name, stm),
                             logger=lambda _c, m: messages.append(m))
        except RuntimeError:
            detail = messages[0].strip().replace("<string>", name) if messages else "syntax error"
            errors.append(f"{name}: cannot parse: {detail}")
    if errors:
        raise InputError(errors[0] + (f" (and {len(errors) - 1} more problems)" if len(errors) > 1 else ""))
    return lines, statements


def _fact_problem(stm: ast.AST, here: str, lines: Dict[Symbol, str]) -> Optional[str]:
    """Why a rule is not an instance fact (``None`` if it is one); records its line."""
    head = stm.head
    if stm.body or head.ast_type != ast.ASTType.Literal or head.sign != ast.Sign.NoSign \
            or head.atom.ast_type != ast.ASTType.SymbolicAtom:
        return f"{here}: an instance may contain only facts, not the rule '{stm}'"
    term = head.atom.symbol
    terms = list(term.arguments) if term.ast_type == ast.ASTType.Pool else [term]
    for t in terms:
        if t.ast_type != ast.ASTType.Function or t.external:
            return f"{here}: not an instance fact: '{stm}'"
        name, arity = t.name, len(t.arguments)
        if name not in SIGNATURES:
            return (f"{here}: unknown predicate {name}/{arity} in '{stm}'"
                    f" (known: {', '.join(f'{k}/{v}' for k, v in SIGNATURES.items())})")
        if SIGNATURES[name] != arity:
            return f"{here}: wrong arity {name}/{arity} in '{stm}', expected {name}/{SIGNATURES[name]}"
        try:
            lines.setdefault(clingo.parse_term(str(t)), here)
        except RuntimeError:  # intervals or pooling: no single symbol
            pass
    return None


def read_texts(texts: Sequence[Tuple[str, str]]) -> Tuple[List[Symbol], Dict[Symbol, str]]:
    """The ground facts of instance texts ``(name, text)`` and their origins.

    Each text is parsed once; the checked statements are grounded as they
    are.  Raises :class:`InputError` for anything that is not a fact.
    """
    origin_lines, statements = _check_statements(texts)
    messages: List[str] = []
    ctl = clingo.Control(["--warn=none", "--warn=operation-undefined"], logger=lambda _c, m: messages.append(m))
    try:
        with ast.ProgramBuilder(ctl) as builder:
            for stm in statements:
                builder.add(stm)
        ctl.ground([("base", [])])
    except RuntimeError:
        raise InputError(f"cannot ground the facts: {' '.join(messages)[:200]}") from None
    undefined = next((m for m in messages if "operation undefined" in m), None)
    if undefined:  # gringo drops such a fact: name it instead of missing it later
        raise InputError(_undefined(undefined, texts))
    return [atom.symbol for atom in ctl.symbolic_atoms], origin_lines


def _undefined(message: str, texts: Sequence[Tuple[str, str]]) -> str:
    """The message for a fact with an undefined arithmetic operation (``1/0``)."""
    term = message.split("operation undefined:", 1)[-1].strip()
    line = message.split(":", 2)[1]
    for name, text in texts:
        lines = text.splitlines()
        if line.isdigit() and int(line) <= len(lines) and term.strip("()").replace(" ", "") in \
                lines[int(line) - 1].replace(" ", ""):
            return f"{name}:{line}: the arithmetic {term} is undefined (the fact would be dropped)"
    return f"the arithmetic {term} is undefined (the fact would be dropped)"


def read_facts(paths: Sequence[str]) -> Tuple[List[Symbol], str, Dict[Symbol, str]]:
    """Read instance files (each once): the ground facts, their sha256 and their origins.

    Raises :class:`InputError` for anything that is not a fact.
    """
    texts: List[Tuple[str, str]] = []
    digest = hashlib.sha256()
    for path in paths:
        try:
            with open(path, "rb") as handle:
                data = handle.read()
        except OSError as err:
            raise InputError(f"cannot read instance file {path}: {err.strerror}") from None
        digest.update(data)
        try:
            texts.append((path, decode(data, path)))  # strict UTF-8, no BOM
        except ResultSyntaxError as err:
            raise InputError(str(err)) from None
    symbols, origin_lines = read_texts(texts)
    return symbols, digest.hexdigest(), origin_lines


def from_symbols(symbols: Iterable[Symbol], sha256: str = "", origin: Optional[Dict[Symbol, str]] = None) -> Instance:
    """Build an :class:`Instance` from ground instance facts.

    Only structural problems (a value of the wrong type) raise here; the
    semantic checks live in :mod:`dmapf.checks`.
    """
    inst = Instance(sha256=sha256, origin=dict(origin or {}))
    vertex_set: Dict[Vertex, None] = {}
    edges: List[Tuple[Vertex, Vertex]] = []
    agent_set: Dict[Agent, None] = {}
    for fact in symbols:
        if fact.name in ("vertex", "edge", "grid", "obstacle", "makespan"):
            _graph_fact(inst, fact, vertex_set, edges)
        elif fact.name in ("agent", "start", "goal", "path"):
            _agent_fact(inst, fact, agent_set)
        elif fact.name in ("join", "leave", "block", "retarget", "delay", "position"):
            _event_fact(inst, fact)
    if inst.grid is not None:
        _grid_graph(inst.grid, inst.obstacles, vertex_set, edges)
    inst.vertices = list(vertex_set)
    inst.adj = {v: [] for v in inst.vertices}
    for u, v in edges:
        if u != v and u in inst.adj and v in vertex_set and v not in inst.adj[u]:
            inst.adj[u].append(v)
    inst.agents = sorted(agent_set)
    inst.blocks.sort(key=lambda b: b[1])
    inst.retargets.sort(key=lambda r: r[2])
    inst.delays.sort(key=lambda d: (d[1], d[0]))
    inst.positions.sort(key=lambda p: (p[2], p[0]))
    return inst


def _number(inst: Instance, sym: Symbol, fact: Symbol) -> int:
    """An integer argument of a fact (raises :class:`InputError` naming the fact)."""
    if sym.type != clingo.SymbolType.Number:
        raise InputError(f"{fact}: expected an integer, got {sym}{_at(inst, fact)}")
    return sym.number


def _graph_fact(inst: Instance, fact: Symbol, vertex_set: Dict[Vertex, None],
                edges: List[Tuple[Vertex, Vertex]]) -> None:
    """vertex/1, edge/2, grid/2, obstacle/1, makespan/1."""
    name, args = fact.name, fact.arguments
    if name in ("vertex", "edge") and inst.graph_fact is None:
        inst.graph_fact = fact
    if name == "vertex":
        vertex_set[args[0]] = None
    elif name == "edge":
        edges.append((args[0], args[1]))
    elif name == "grid":
        grid = (_number(inst, args[0], fact), _number(inst, args[1], fact))
        if grid[0] * grid[1] > MAX_CELLS:  # (non-positive sizes: the checks)
            raise InputError(f"{fact}: more than {MAX_CELLS} cells, the bound of this tool{_at(inst, fact)}")
        if inst.grid is not None and inst.grid != grid:
            raise InputError(f"{fact}: a second grid/2 fact{_at(inst, fact)}")
        inst.grid = grid
    elif name == "obstacle":
        inst.obstacles.add(args[0])
    else:
        m = _number(inst, args[0], fact)
        if m > MAX_MAKESPAN:  # (a negative one: the checks)
            raise InputError(f"{fact}: above {MAX_MAKESPAN}, the bound of this tool{_at(inst, fact)}")
        if inst.makespan is not None and inst.makespan != m:
            raise InputError(f"{fact}: a second makespan/1 fact (makespan({inst.makespan}) given too){_at(inst, fact)}")
        inst.makespan = m


def _agent_fact(inst: Instance, fact: Symbol, agent_set: Dict[Agent, None]) -> None:
    """agent/1, start/2, goal/2, path/3 (a second value for a key is recorded as a duplicate)."""
    name, args = fact.name, fact.arguments
    if name == "agent":
        agent_set[args[0]] = None
        return
    if name == "path":
        steps = inst.paths.setdefault(args[0], {})
        key, value = _number(inst, args[1], fact), args[2]
    else:
        steps, key, value = (inst.start if name == "start" else inst.goal), args[0], args[1]
    if key in steps and steps[key] != value:
        inst.duplicates.append(fact)
    steps.setdefault(key, value)


def _event_fact(inst: Instance, fact: Symbol) -> None:
    """join/2, leave/2, block/2, retarget/3, delay/3 (time second), position/3."""
    name, args = fact.name, fact.arguments
    if name == "delay":
        inst.delays.append((args[0], _number(inst, args[1], fact), _number(inst, args[2], fact)))
        return
    when = _number(inst, args[-1], fact)
    if name in ("join", "leave"):
        times = inst.joins if name == "join" else inst.leaves
        if args[0] in times:
            raise InputError(f"{fact}: a second {name}/2 of agent {args[0]} (it {name}s once, "
                             f"at t={times[args[0]]}){_at(inst, fact)}")
        times[args[0]] = when
        return
    if name == "retarget" and any(a == args[0] and t == when for a, _g, t in inst.retargets):
        raise InputError(f"{fact}: a second retarget/3 of agent {args[0]} at t={when}{_at(inst, fact)}")
    if name == "block":
        inst.blocks.append((args[0], when))
    elif name == "position":
        inst.positions.append((args[0], args[1], when))
    else:
        inst.retargets.append((args[0], args[1], when))


def _grid_graph(grid: Tuple[int, int], obstacles: Set[Vertex], vertex_set: Dict[Vertex, None],
                edges: List[Tuple[Vertex, Vertex]]) -> None:
    """The cells (X,Y) of a grid that are not obstacles, 4-connected (MovingAI's convention)."""
    width, height = grid
    cells = [[xy(x, y) for x in range(width)] for y in range(height)]
    for y in range(height):
        for x in range(width):
            if cells[y][x] not in obstacles:
                vertex_set[cells[y][x]] = None
    for y in range(height):
        for x in range(width):
            u = cells[y][x]
            if u in obstacles:
                continue
            for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if 0 <= nx < width and 0 <= ny < height and cells[ny][nx] not in obstacles:
                    edges.append((u, cells[ny][nx]))


def _at(inst: Instance, fact: Symbol) -> str:
    where = inst.where(fact)
    return f" ({where})" if where else ""


def load(paths: Sequence[str]) -> Instance:
    """Read instance files into an :class:`Instance` (raises :class:`InputError`)."""
    symbols, sha, origin = read_facts(paths)
    return from_symbols(symbols, sha, origin)


def load_text(text: str, name: str = "<instance>") -> Instance:
    """Read instance text into an :class:`Instance` (raises :class:`InputError`)."""
    symbols, origin = read_texts([(name, text)])
    return from_symbols(symbols, hashlib.sha256(text.encode()).hexdigest(), origin)
