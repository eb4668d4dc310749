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
from typing import AbstractSet, Dict, List, Optional, Set, Tuple

#: ``(lo, hi, part)``: the part may be at the vertex at times lo..hi
Entry = Tuple[int, int, int]
#: by vertex, as the text the facts print (a str hashes in Python; a clingo
#: Symbol through a foreign call: 2.3 million of them on warehouse 100)
Chain = Dict[str, List[Entry]]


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


def _live(entries: List[Entry], gone: AbstractSet[int], since: Optional[int] = None) -> List[Entry]:
    """``entries`` without those of released parts (``gone``) and, with
    ``since``, those that end before it; pruned in place."""
    stale = since is not None and bool(entries) and entries[0][1] < since
    if stale or (gone and any(e[2] in gone for e in entries)):
        entries[:] = [e for e in entries if (since is None or e[1] >= since) and e[2] not in gone]
    return entries


def lookup(chain: Chain, v: str, lo: int, hi: int, gone: AbstractSet[int] = frozenset()) -> List[Entry]:
    """The latest entries of ``chain`` covering ``v`` at ``lo..hi`` (none of the parts ``gone``)."""
    entries = chain.get(v)
    return cover(_live(entries, gone), lo, hi) if entries else []


def link(chain: Chain, v: str, lo: int, hi: int, part: int, since: int,
         gone: AbstractSet[int] = frozenset()) -> List[Entry]:
    """Append ``part`` to ``v``'s chain; return its predecessors.

    Entries that end before ``since`` can never be joined again, and those of
    released parts (``gone``: their atoms are false for good) need not be:
    both are dropped.  What a dropped entry's successors derive stays sound,
    as the latest remaining entry's chain atoms cover every earlier part.
    """
    entries = chain.get(v)
    if entries is None:
        chain[v] = [(lo, hi, part)]
        return []
    pieces = cover(_live(entries, gone, since), lo, hi)
    entries.append((lo, hi, part))
    return pieces


@dataclass
class Chains:
    """The vertex chain and the crossing chain of one kind of part."""

    vertex: Chain = field(default_factory=dict)
    cross: Chain = field(default_factory=dict)
    #: released parts (slots whose ``candidate`` and plan versions whose
    #: ``fixed`` external is released): their entries are dropped when met
    gone: Set[int] = field(default_factory=set)


#: the predicate names of the links a part gets: own vertex chain, own
#: crossing chain, other kind's vertex chain, other kind's crossing chain
SLOT_LINKS = ("prev", "xprev", "hprev", "hxprev")
HOLD_LINKS = ("hold_prev", "hold_xprev", "hold_sprev", "hold_sxprev")


def crossing_steps(lo: int, hi: int, ends: List[Tuple[int, int]], first: int, last: int) -> List[Tuple[int, int]]:
    """The steps at which a part may cross an edge {U,W} named by U (its smaller end).

    The part may be at U at ``lo..hi`` and at each such W at the interval in
    ``ends``; it crosses at T from U at T-1 to W at T, or the reverse, within
    ``first+1..last``.  Merged, in order.
    """
    spans = sorted((max(a, first + 1), min(b, last)) for lw, hw in ends
                   for a, b in ((max(lo + 1, lw), min(hi + 1, hw)), (max(lw + 1, lo), min(hw + 1, hi))))
    merged: List[Tuple[int, int]] = []
    for a, b in spans:
        if a > b:
            continue
        if merged and a <= merged[-1][1] + 1:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return merged


def links(lines: List[str], ident: int, sv: str, lo: int, hi: int, first: int, last: int,
          own: Chains, other: Chains, names: Tuple[str, str, str, str], since: int) -> None:
    """Append the chain-link facts of plan version ``ident``, which is at vertex ``sv`` at ``lo..hi``.

    It joins its own chains and looks up the latest elements of the other
    kind's; a crossing of an edge {v,w} at T needs v at T-1 or T, so
    crossings cover ``lo..hi+1`` within ``first+1..last``.  (Filing only
    the steps where the version moves made KRR-SU's crowded 20x20_v4
    Instance 4 stop at 60 s: README "Where a run's time goes inside clingo".)
    """
    vertex_links(lines, ident, sv, lo, hi, own, other, names, since)
    xlo, xhi = max(lo, first + 1), min(hi + 1, last)
    if xlo <= xhi:
        cross_links(lines, ident, sv, xlo, xhi, own, other, names, since)


def vertex_links(lines: List[str], ident: int, sv: str, lo: int, hi: int, own: Chains, other: Chains,
                 names: Tuple[str, str, str, str], since: int) -> None:
    """The vertex-chain links of part ``ident`` at ``sv`` over ``lo..hi``."""
    prev, _xprev, oprev, _oxprev = names
    for a, b, q in link(own.vertex, sv, lo, hi, ident, since, own.gone):
        lines.append(f"{prev}({ident},{sv},{a},{b},{q}).")
    for a, b, q in lookup(other.vertex, sv, lo, hi, other.gone):
        lines.append(f"{oprev}({ident},{sv},{a},{b},{q}).")


def cross_links(lines: List[str], ident: int, su: str, lo: int, hi: int, own: Chains, other: Chains,
                names: Tuple[str, str, str, str], since: int) -> None:
    """The crossing-chain links of part ``ident`` for the edges named by ``su``
    (their smaller end) at the steps ``lo..hi``."""
    _prev, xprev, _oprev, oxprev = names
    for a, b, q in link(own.cross, su, lo, hi, ident, since, own.gone):
        lines.append(f"{xprev}({ident},{su},{a},{b},{q}).")
    for a, b, q in lookup(other.cross, su, lo, hi, other.gone):
        lines.append(f"{oxprev}({ident},{su},{a},{b},{q}).")
