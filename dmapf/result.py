"""The result contract: a facts file with plans, status, changes, metrics.

Written atomically (temporary file in the same directory, then
``os.replace``), so a reader never sees a partial result.
"""
from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Set, Tuple

from clingo.symbol import Function, Number, String, Symbol, SymbolType, parse_term

Agent = Symbol
Vertex = Symbol


@dataclass
class Result:
    """Everything a run reports."""

    plans: Dict[Agent, Dict[int, Vertex]] = field(default_factory=dict)
    status: str = "solved"
    changed: Set[Agent] = field(default_factory=set)
    metrics: Dict[str, int] = field(default_factory=dict)
    meta: Dict[str, str] = field(default_factory=dict)
    unplaced: List[Agent] = field(default_factory=list)
    unreachable: List[Agent] = field(default_factory=list)
    #: a stopped run (``status(interrupted)``): plans cut where an unprocessed event invalidates them
    stopped: List[Agent] = field(default_factory=list)
    #: ``(time, status, changed, time_ms)`` per event time
    events: List[Tuple[int, str, int, int]] = field(default_factory=list)
    #: the time each joiner entered the map (later than its join time if it
    #: waited at the entrance; its plan starts there)
    entered: Dict[Agent, int] = field(default_factory=dict)
    #: every fact as read from a file or model (see :func:`from_symbols`);
    #: empty for a result built in code.  Not part of equality or the output.
    facts: List[Symbol] = field(default_factory=list, compare=False, repr=False)

    def symbols(self) -> List[Symbol]:
        """The result as a list of facts, in a deterministic order."""
        out: List[Symbol] = []
        for key in sorted(self.meta):
            out.append(Function("meta", [parse_term(key), String(self.meta[key])]))
        out.append(Function("status", [Function(self.status)]))
        for agent in sorted(self.plans):
            for time in sorted(self.plans[agent]):
                out.append(Function("plan", [agent, Number(time), self.plans[agent][time]]))
        for agent in sorted(self.entered):
            out.append(Function("entered", [agent, Number(self.entered[agent])]))
        for agent in sorted(self.changed):
            out.append(Function("changed", [agent]))
        for agent in sorted(self.unplaced):
            out.append(Function("unplaced", [agent]))
        for agent in sorted(self.unreachable):
            out.append(Function("unreachable", [agent]))
        for agent in sorted(self.stopped):
            out.append(Function("stopped", [agent]))
        for time, status, changed, ms in self.events:
            out.append(Function("event_result", [Number(time), Function(status), Number(changed), Number(ms)]))
        for name in sorted(self.metrics):
            out.append(Function("metric", [Function(name), Number(int(self.metrics[name]))]))
        return out

    def text(self) -> str:
        """The result as the text of a facts file."""
        return "".join(f"{sym}.\n" for sym in self.symbols())


def write(path: str, result: Result) -> None:
    """Write ``result`` to ``path`` atomically.

    A path that exists and is not a regular file (``/dev/null``, a pipe,
    ``/dev/stdout``) is written to as it is: replacing it would destroy a
    device node.
    """
    if os.path.exists(path) and not os.path.isfile(path) and not os.path.isdir(path):
        with open(path, "w") as out:
            out.write(result.text())
        return
    directory = os.path.dirname(os.path.abspath(path))
    handle, tmp = tempfile.mkstemp(prefix=".dmapf-", suffix=".lp", dir=directory)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a result is not
    try:
        with os.fdopen(handle, "w") as out:
            out.write(result.text())
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class ResultSyntaxError(RuntimeError):
    """A result text that is not a list of ground facts (or not UTF-8)."""


#: the tokens of a facts file, as :class:`clingo.Symbol` prints them; ``bad`` is anything else
_TOKEN = re.compile(r"""
    (?P<space>[ \t\r\n]+)
  | (?P<comment>%\*.*?\*%|%(?!\*)[^\n]*)
  | (?P<number>-?(?:0|[1-9][0-9]*)(?![0-9A-Za-z_']))
  | (?P<name>_*[a-z][A-Za-z0-9_']*)
  | (?P<string>"(?:[^"\\\x00-\x08\x0a-\x1f\x7f]|\\["\\n])*")
  | (?P<punct>[(),.])
  | (?P<bad>.)
""", re.VERBOSE | re.DOTALL)
_ESCAPES = {'\\"': '"', "\\\\": "\\", "\\n": "\n"}
#: deepest term nesting read (a guard against hostile input, far above any vertex term)
MAX_DEPTH = 100
_INT_MIN, _INT_MAX = -2 ** 31, 2 ** 31 - 1

#: a term as a plain Python value, to share equal symbols: an int, ``("", string)``
#: or ``(name, argument keys)``
_Key = object
#: one fact as read: the symbol, its name and its arguments
_Fact = Tuple[Symbol, str, List[Symbol]]


def decode(data: bytes, name: str) -> str:
    """The text of a facts file: strict UTF-8 without a byte order mark.

    Raises :class:`ResultSyntaxError` naming ``name`` and where the bad byte is.
    """
    if data.startswith(b"\xef\xbb\xbf"):
        raise ResultSyntaxError(f"{name}: starts with a UTF-8 byte order mark (BOM); save it without one")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise ResultSyntaxError(f"{name}: invalid UTF-8 at line {line} (byte {err.start}: "
                                f"{data[err.start:err.start + 1]!r}, {err.reason})") from None


_INT = r"-?(?:0|[1-9][0-9]*)"
_NAME = r"_*[a-z][A-Za-z0-9_']*"
#: the usual fact, read in one step: arguments are integers, constants or flat tuples
_SIMPLE = re.compile(rf"""[ \t\r\n]*({_NAME})\(((?:{_INT}|{_NAME}|\((?:{_INT}|{_NAME})(?:,(?:{_INT}|{_NAME}))+\))
                      (?:,(?:{_INT}|{_NAME}|\((?:{_INT}|{_NAME})(?:,(?:{_INT}|{_NAME}))+\)))*)\)\.""", re.VERBOSE)
_ATOM = re.compile(rf"({_INT})|({_NAME})")
_SIMPLE_ARG = re.compile(rf"({_INT})|({_NAME})|\(([^()]*)\)")


class _Parser:
    """Recursive descent over the text of ground facts ``name(term,...).``.

    Equal terms are built once (by their :data:`_Key`): building a
    :class:`clingo.Symbol` costs far more than a dictionary look-up.  The
    usual facts (see :data:`_SIMPLE`) are read by one regular expression.
    """

    def __init__(self, text: str, name: str) -> None:
        self.text, self.name = text, name
        self.at = 0  # where the current token starts
        self.kind, self.value, self.end = "", "", 0
        self.symbols: Dict[_Key, Symbol] = {}

    def advance(self) -> None:
        """Move to the next token after ``end``, skipping spaces and comments."""
        pos = self.end
        while True:
            found = _TOKEN.match(self.text, pos)
            if found is None:
                self.at, self.kind, self.value, self.end = pos, "", "", pos
                return
            kind = found.lastgroup or "bad"
            if kind not in ("space", "comment"):
                self.at, self.kind, self.value, self.end = pos, kind, found.group(), found.end()
                if kind == "bad":
                    raise self.error("unexpected character", "(a result holds only ground facts)")
                return
            pos = found.end()

    def error(self, what: str, hint: str = "") -> ResultSyntaxError:
        """A syntax error at the current token."""
        line = self.text.count("\n", 0, self.at) + 1
        got = repr(self.text[self.at:self.at + 20].split("\n")[0]) if self.kind else "the end of the file"
        return ResultSyntaxError(f"{self.name}:{line}: {what}, got {got}" + (f" {hint}" if hint else ""))

    def expect(self, text: str) -> None:
        """Consume the token ``text``."""
        if self.value != text or self.kind == "string":
            raise self.error(f"expected {text!r}")
        self.advance()

    def facts(self) -> List[Tuple[_Key, _Fact]]:
        """Every fact of the file, in order, with its key."""
        out: List[Tuple[_Key, _Fact]] = []
        while True:
            found = _SIMPLE.match(self.text, self.end)
            if found is not None:
                self.end = found.end()
                out.append(self.simple(found.group(1), found.group(2)))
                continue
            self.advance()
            if not self.kind:
                return out
            if self.kind != "name":
                raise self.error("expected a fact")
            name = self.value
            self.advance()
            args, keys, comma = self.arguments(0) if self.value == "(" else ([], (), False)
            if comma:
                raise self.error(f"a comma before ')' belongs to tuples, not to {name}(...)")
            key = (name, keys)
            sym = self.symbols.get(key)
            if sym is None:
                sym = self.symbols[key] = Function(name, args)
            out.append((key, (sym, name, args)))
            if self.value != ".":
                raise self.error("expected '.'")

    def simple(self, name: str, text: str) -> Tuple[_Key, _Fact]:
        """A fact matched by :data:`_SIMPLE`: ``name`` and its argument text."""
        keys: List[_Key] = []
        for number, const, inner in _SIMPLE_ARG.findall(text):
            if number or const:
                keys.append(self.atom(number, const))
            else:
                keys.append(("", tuple(self.atom(n, c) for n, c in _ATOM.findall(inner))))
        args = [self.symbol(k) for k in keys]
        key = (name, tuple(keys))
        return key, (self.symbol(key), name, args)

    def atom(self, number: str, const: str) -> _Key:
        """The key of an integer (range-checked) or a constant."""
        if not number:
            return (const, ())
        value = int(number)
        if not _INT_MIN <= value <= _INT_MAX:
            self.at, self.kind = self.text.rfind(number, 0, self.end), "number"
            raise self.error("an integer must fit in 32 bits")
        return value

    def term(self, depth: int) -> Tuple[Symbol, _Key]:
        """One ground term (number, string, constant, function or tuple) and its key.

        On entry the current token is the term's first; on exit the one after it.
        """
        if depth > MAX_DEPTH:
            raise self.error(f"terms nested deeper than {MAX_DEPTH}")
        kind, text = self.kind, self.value
        key: _Key
        if kind == "number":
            key = self.atom(text, "")
            self.advance()
        elif kind == "string":
            key = ("", re.sub(r'\\["\\n]', lambda m: _ESCAPES[m.group()], text[1:-1]))
            self.advance()
        elif kind == "name" or (kind == "punct" and text == "("):
            name = text if kind == "name" else ""
            if name:
                self.advance()
            args, keys, comma = self.arguments(depth) if self.value == "(" or not name else ([], (), False)
            if not name and len(args) == 1 and not comma:
                return args[0], keys[0]  # a term in parentheses, not a tuple
            if name and comma:
                raise self.error(f"a comma before ')' belongs to tuples, not to {name}(...)")
            key = (name, keys)
        else:
            raise self.error("expected a term")
        return self.symbol(key), key

    def symbol(self, key: _Key) -> Symbol:
        """The symbol of a key, built once."""
        sym = self.symbols.get(key)
        if sym is None:
            if isinstance(key, int):
                sym = Number(key)
            elif isinstance(key[1], str):  # type: ignore[index]
                sym = String(key[1])  # type: ignore[index]
            else:
                sym = Function(key[0], [self.symbol(k) for k in key[1]])  # type: ignore[index]
            self.symbols[key] = sym
        return sym

    def arguments(self, depth: int) -> Tuple[List[Symbol], Tuple[_Key, ...], bool]:
        """``(t1,...,tn)``, possibly empty, and whether a comma ends it (as in ``(1,)``)."""
        self.expect("(")
        args: List[Symbol] = []
        keys: List[_Key] = []
        comma = False
        while self.value != ")" or self.kind != "punct":
            sym, key = self.term(depth + 1)
            args.append(sym)
            keys.append(key)
            comma = self.value == "," and self.kind == "punct"
            if comma:
                self.advance()
            elif self.value != ")" or self.kind != "punct":
                raise self.error("expected ',' or ')'")
        self.advance()
        return args, tuple(keys), comma


def parse_facts(text: str, name: str = "<text>") -> List[Symbol]:
    """The ground facts of a result text, in order; nothing is grounded or run.

    Only what :class:`clingo.Symbol` prints is accepted (plus ``%`` comments):
    no rules, directives, variables, intervals, pools or arithmetic.  Raises
    :class:`ResultSyntaxError` naming ``name`` and the line.
    """
    return [fact[0] for _key, fact in _Parser(text, name).facts()]


def parse(text: str, name: str = "<text>") -> Result:
    """Parse the text of a result file (see :func:`parse_facts`)."""
    res = Result(status="")
    seen: Set[_Key] = set()
    for key, fact in _Parser(text, name).facts():
        if key not in seen:
            seen.add(key)
            res.facts.append(fact[0])
            _add_fact(res, *fact)
    res.events.sort()
    return res


def from_symbols(symbols: Iterable[Symbol]) -> Result:
    """A :class:`Result` from result facts (a file's, or a printed model's).

    Facts that repeat are read once.  Every fact is kept in
    :attr:`Result.facts`; the fields hold only the well-formed ones, the first
    of several for one key (agent and time, metric name, meta key), so a
    reader never fails on a malformed fact and :mod:`dmapf.validate` can name
    it.
    """
    res = Result(status="")
    seen: Set[Symbol] = set()
    for sym in symbols:
        if sym not in seen:
            seen.add(sym)
            res.facts.append(sym)
            if sym.type == SymbolType.Function:
                _add_fact(res, sym, sym.name, sym.arguments)
    res.events.sort()
    return res


def _is_int(sym: Symbol) -> bool:
    """Whether ``sym`` is an integer."""
    return sym.type == SymbolType.Number


def _is_name(sym: Symbol) -> bool:
    """Whether ``sym`` is a constant such as ``solved``."""
    return sym.type == SymbolType.Function and sym.positive and bool(sym.name) and not sym.arguments


def _add_fact(res: Result, sym: Symbol, name: str, args: List[Symbol]) -> None:
    """Enter one fact into the fields of ``res`` if it is well-formed."""
    arity = len(args) if sym.positive else -1
    if name == "plan" and arity == 3 and _is_int(args[1]):
        res.plans.setdefault(args[0], {}).setdefault(args[1].number, args[2])
    elif name == "status" and arity == 1 and _is_name(args[0]):
        res.status = res.status or args[0].name
    elif name == "entered" and arity == 2 and _is_int(args[1]):
        res.entered.setdefault(args[0], args[1].number)
    elif name == "changed" and arity == 1:
        res.changed.add(args[0])
    elif name == "unplaced" and arity == 1:
        res.unplaced.append(args[0])
    elif name == "unreachable" and arity == 1:
        res.unreachable.append(args[0])
    elif name == "stopped" and arity == 1:
        res.stopped.append(args[0])
    elif name == "metric" and arity == 2 and _is_name(args[0]) and _is_int(args[1]):
        res.metrics.setdefault(args[0].name, args[1].number)
    elif name == "meta" and arity == 2 and args[0].type == SymbolType.Function \
            and args[1].type == SymbolType.String:
        res.meta.setdefault(str(args[0]), args[1].string)
    elif name == "event_result" and arity == 4 and all(_is_int(args[i]) for i in (0, 2, 3)) \
            and _is_name(args[1]):
        res.events.append((args[0].number, args[1].name, args[2].number, args[3].number))


#: the largest facts file read (a hostile ``/dev/zero`` must not exhaust the memory)
MAX_BYTES = 256 * 2 ** 20


def read_bytes(path: str) -> bytes:
    """The bytes of a file, read once and at most :data:`MAX_BYTES` of them.

    Raises :class:`OSError` if it cannot be read, :class:`ResultSyntaxError`
    if it is larger.
    """
    with open(path, "rb") as handle:
        data = handle.read(MAX_BYTES + 1)
    if len(data) > MAX_BYTES:
        raise ResultSyntaxError(f"{path}: more than {MAX_BYTES} bytes, the most a facts file may hold")
    return data


def read(path: str) -> Result:
    """Read a result file (read once, so pipes work too).

    Raises :class:`OSError` if it cannot be read and
    :class:`ResultSyntaxError` (a :class:`RuntimeError`) if it is too large
    (see :data:`MAX_BYTES`) or not UTF-8 ground facts.
    """
    return parse(decode(read_bytes(path), path), path)
