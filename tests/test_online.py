"""The online protocols (issue 17, part 3): ``--online --format json`` and the facts protocol's errors.

Each session runs in-process through :func:`dmapf.online.online_session`; the
plans it reports are put together into one result (the instance plus every
accepted batch) and checked by the validator.
"""
from __future__ import annotations

import io
import json
from typing import Dict, List, Tuple

from clingo.symbol import Symbol, parse_term

from conftest import load_text
from dmapf.grounding import Stopper
from dmapf.online import ONLINE_MARKER, online_session
from dmapf.options import Options
from dmapf.result import Result
from dmapf.validate import validate

GRID = "grid(5,5). makespan(30). agent(1). start(1,(0,0)). goal(1,(4,4)).\n"
JOIN2 = "agent(2). start(2,(4,4)). goal(2,(0,0)). join(2,3)."


def session(lines: List[str], fmt: str = "json", text: str = GRID) -> Tuple[int, List[str]]:
    """Run a session; its exit code and its output lines."""
    out = io.StringIO()
    code = online_session(load_text(text), Options(online=True, format=fmt), Stopper(), None,
                          io.StringIO("".join(lines)), out)
    return code, out.getvalue().splitlines()


def batch(t: int, facts: str) -> str:
    return json.dumps({"time": t, "facts": facts}) + "\n"


def replay(text: str, answers: List[Dict], accepted: List[str]) -> List[str]:
    """The validator's verdict on the plans the answers built, from t on each."""
    plans: Dict[Symbol, Dict[int, Symbol]] = {}
    entered: Dict[Symbol, int] = {}
    for reply in answers:
        for name, delta in reply["plans"].items():
            a = parse_term(name)
            kept = {t: v for t, v in plans.get(a, {}).items() if t < reply["time"]}
            kept.update({delta["from"] + i: parse_term(v) for i, v in enumerate(delta["path"])})
            plans[a] = kept
        entered.update({parse_term(a): t for a, t in reply["entered"].items()})
    inst = load_text(text + "\n".join(accepted) + "\n")
    res = Result(plans=plans, entered={a: t for a, t in entered.items() if a in inst.joins})
    return validate(inst, res)


def test_json_answers_carry_only_what_changed() -> None:
    code, out = session([batch(3, JOIN2), batch(5, "delay(1,5,2).")])
    first, join, delay = (json.loads(line) for line in out)
    assert first["ok"] and first["new"] == ["1"] and first["plans"]["1"]["from"] == 0
    assert join["status"] == "solved" and join["new"] == ["2"] and list(join["plans"]) == ["2"]
    assert join["plans"]["2"]["from"] == 3 and join["plans"]["2"]["path"][0] == "(4,4)"
    assert join["entered"] == {"2": 3} and join["metrics"]["entry_wait"] == 0
    assert delay["changed"][0] == "1" and delay["plans"]["1"]["from"] == 5
    assert delay["metrics"]["changed"] == len(delay["changed"]) and delay["metrics"]["solve_calls"] >= 1
    assert code == 10
    assert replay(GRID, [first, join, delay], [JOIN2, "delay(1,5,2)."]) == []


def test_json_errors_name_the_line_and_change_nothing() -> None:
    bad = 'agent(3). start(3,(4,4) goal(3,(0,0)). join(3,4).'
    # (0,4) is two steps or more from every cell agent 2 can reach from (4,4) by t=5
    lines = [batch(3, JOIN2), batch(4, bad), "not json\n", batch(5, "delay(1,5,2). delay(9,5,1)."),
             batch(6, "position(2,(0,4),6)."), batch(2, "block((2,2),2)."), batch(7, "block((2,2),8).")]
    _code, out = session(lines)
    replies = [json.loads(line) for line in out]
    errors = [r for r in replies if not r["ok"]]
    assert [r["line"] for r in errors] == [2, 3, 4, 5, 6, 7]
    assert all(r["state"] == "unchanged" for r in errors)
    assert errors[0]["error"].startswith("batch: cannot parse: batch:1:") and errors[0]["input"] == lines[1].strip()
    assert errors[2]["error"] == "delay(9,5,1): unknown agent 9"
    assert errors[3]["error"].startswith("position(2,(0,4),6): (0,4) is not one step from")
    assert errors[4]["error"] == "block((2,2),2): time 2 is before the last event time 3"
    assert errors[5]["error"] == "the batch is at t=7, but it has events at t=8"
    # nothing of the refused batches happened: a valid delay afterwards still works
    _code, out = session(lines + [batch(9, "delay(2,9,1).")])
    last = json.loads(out[-1])
    assert last["ok"] and last["changed"] == ["2"]


def test_facts_protocol_errors_carry_the_line_and_the_state() -> None:
    lines = [JOIN2 + "\n", ONLINE_MARKER + "\n",
             "block((2,2),5).\nleave(7,9).\n", ONLINE_MARKER + "\n",
             "retarget(1,(0,4),6).\nagent(4). start(4,(1,1) goal(4,(0,0)).\n", ONLINE_MARKER + "\n"]
    _code, out = session(lines, fmt="facts")
    answers = "\n".join(out).split(ONLINE_MARKER)
    assert "entered(2,3)." in answers[1] and "event_result(3,solved," in answers[1]
    assert answers[2].strip().splitlines() == [
        'error("leave(7,9): unknown agent 7").', 'error_line(2,"leave(7,9).").', "state(unchanged)."]
    assert answers[3].strip().splitlines()[1] == 'error_line(2,"agent(4). start(4,(1,1) goal(4,(0,0)).").'


def test_a_waiting_joiner_in_json() -> None:
    # agent 1 is on (1,0) at t=1 on its way: agent 2 joining there waits
    text = ("grid(4,2). makespan(8). obstacle((0,1)). obstacle((2,1)). obstacle((3,1)).\n"
            "agent(1). start(1,(0,0)). goal(1,(3,0)).\n")
    facts = "agent(2). start(2,(1,0)). goal(2,(1,1)). join(2,1)."
    _code, out = session([batch(1, facts)], text=text)
    reply = json.loads(out[1])
    assert reply["status"] == "solved" and reply["entered"]["2"] > 1
    assert reply["metrics"]["entry_wait"] == reply["entered"]["2"] - 1
    assert replay(text, [json.loads(out[0]), reply], [facts]) == []


def test_facts_protocol_says_when_a_later_time_of_the_batch_failed() -> None:
    # the join at t=3 is processed; the position at t=5 (not one step from agent 2) is refused then
    lines = [JOIN2 + "\nposition(2,(0,0),5).\n", ONLINE_MARKER + "\n"]
    _code, out = session(lines, fmt="facts")
    answer = "\n".join(out).split(ONLINE_MARKER)[1].strip().splitlines()
    assert answer[0].startswith('error("position(2,(0,0),5): (0,0) is not one step from')
    assert answer[1:] == ['error_line(2,"position(2,(0,0),5).").', "state(changed).", answer[3]]
    assert answer[3].startswith("event_result(3,solved,")
