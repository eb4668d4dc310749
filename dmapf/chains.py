"""Chain links: how each new part learns its predecessors (encodings/conflict.lp).

Slots and plan versions are grounded lazily, one part at a time, so a
per-vertex ``#count`` could not see later parts.  Instead every vertex (and
every undirected edge, named by its smaller end) keeps a *chain* per kind:
the parts that may be there, interval by interval.  A new part is told, for
each interval of its window, the latest earlier part on its own chain
(``prev``) and on the other kind's chain (``hprev``); the encoding then
builds sequential counters over them.  Everything here is pure bookkeeping
over plain dicts; nothing talks to clingo.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Tuple

from clingo.symbol import Symbol

#: ``(lo, hi, part)``: the part may be at the vertex at times lo..hi
Entry = Tuple[int, int, int]
Chain = Dict[Symbol, List[Entry]]


def cover(entries: List[Entry], lo: int, hi: int) -> List[Entry]:
    """Split ``lo..hi`` into pieces, each with the latest entry covering it."""
    remaining = [(lo, hi)]
    pieces: List[Entry] = []
    for a, b, q in reversed(entries):
        if not remaining:
            break
        rest = []
        for x, y in remaining:
            s, e = max(x, a), min(y, b)
            if s > e:
                rest.append((x, y))
                continue
            pieces.append((s, e, q))
            if x < s:
                rest.append((x, s - 1))
            if e < y:
                rest.append((e + 1, y))
        remaining = rest
    return pieces


def lookup(chain: Chain, v: Symbol, lo: int, hi: int) -> List[Entry]:
    """The latest entries of ``chain`` covering ``v`` at ``lo..hi``."""
    entries = chain.get(v)
    return cover(entries, lo, hi) if entries else []


def link(chain: Chain, v: Symbol, lo: int, hi: int, part: int, since: int) -> List[Entry]:
    """Append ``part`` to ``v``'s chain; return its predecessors.

    Entries that end before ``since`` can never be joined again (every new
    part starts at or after the current event time) and are dropped.
    """
    entries = chain.get(v)
    if entries is None:
        chain[v] = [(lo, hi, part)]
        return []
    if entries and entries[0][1] < since:
        entries[:] = [e for e in entries if e[1] >= since]
    pieces = cover(entries, lo, hi)
    entries.append((lo, hi, part))
    return pieces


@dataclass
class Chains:
    """The vertex chain and the crossing chain of one kind of part."""

    vertex: Chain = field(default_factory=dict)
    cross: Chain = field(default_factory=dict)


#: the predicate names of the links a part gets: own vertex chain, own
#: crossing chain, other kind's vertex chain, other kind's crossing chain
SLOT_LINKS = ("prev", "xprev", "hprev", "hxprev")
HOLD_LINKS = ("hold_prev", "hold_xprev", "hold_sprev", "hold_sxprev")


def links(lines: List[str], ident: int, v: Symbol, sv: str, lo: int, hi: int, first: int, last: int,
          own: Chains, other: Chains, names: Tuple[str, str, str, str], since: int) -> None:
    """Append the chain-link facts of part ``ident``, which may be at ``v`` at ``lo..hi``.

    The part joins its own chains and looks up the latest elements of the
    other kind's; a crossing of an edge {v,w} at T needs v at T-1 or T, so
    crossings cover ``lo..hi+1`` within ``first+1..last``.  ``sv`` is
    ``str(v)``.
    """
    prev, xprev, oprev, oxprev = names
    for a, b, q in link(own.vertex, v, lo, hi, ident, since):
        lines.append(f"{prev}({ident},{sv},{a},{b},{q}).")
    for a, b, q in lookup(other.vertex, v, lo, hi):
        lines.append(f"{oprev}({ident},{sv},{a},{b},{q}).")
    xlo, xhi = max(lo, first + 1), min(hi + 1, last)
    if xlo <= xhi:
        for a, b, q in link(own.cross, v, xlo, xhi, ident, since):
            lines.append(f"{xprev}({ident},{sv},{a},{b},{q}).")
        for a, b, q in lookup(other.cross, v, xlo, xhi):
            lines.append(f"{oxprev}({ident},{sv},{a},{b},{q}).")
