"""Reading a model from its atoms' text (``Outcome.texts``, ``Parts.extract``,
``Outcome.replanned``): vertex terms of any shape, commas inside them included."""
from __future__ import annotations

from types import SimpleNamespace

from clingo.symbol import Number, parse_term

from dmapf.grounding import Outcome
from dmapf.parts import Parts


def test_extract_reads_plans_of_the_asked_slots_only() -> None:
    atoms = [parse_term(s) for s in ('at(3,(1,2),7)', 'at(3,"a,b",8)', 'at(4,(5,6),7)',
                                     'replan(3)', 'hit(3,swap((1,2),(1,3)),8)', 'at(3,v(9,(0,1)),9)')]
    outcome = Outcome(sat=True, atoms=atoms)
    plans = Parts.extract(SimpleNamespace(epoch=10), outcome, {Number(1): 3})
    assert plans == {Number(1): {17: parse_term("(1,2)"), 18: parse_term('"a,b"'),
                                 19: parse_term("v(9,(0,1))")}}


def test_replanned_names_the_slots_of_replan_atoms() -> None:
    outcome = Outcome(sat=True, atoms=[parse_term(s) for s in ("replan(3)", "replan(12)", "at(3,(1,2),0)",
                                                                "replanned(7)")])
    assert outcome.replanned() == {3, 12}


def test_texts_follow_the_latest_model() -> None:
    outcome = Outcome(sat=True, atoms=[parse_term("replan(1)")])
    assert outcome.replanned() == {1}
    outcome.atoms = [parse_term("replan(2)")]  # a better model replaces the atoms
    assert outcome.texts == ["replan(2)"] and outcome.replanned() == {2}
