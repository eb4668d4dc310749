% ==========================================================================
% lesson2/wrong.lp -- exercise solution: a goal test without query(t)
%
% Purpose: show why the goal test of incmode.lp is guarded by query(t):
% here it is stated in step(t) instead, so the test of horizon 1 stays in
% the program for good and no later horizon can satisfy it.
% Run:  clingo docs/tutorial/lesson2/wrong.lp docs/tutorial/lesson1/corridor.lp
%              -c imax=8
% ==========================================================================

#include "incmode.lp".

#program step(t).
% --- test (wrong): every agent is at its goal at *every* horizon so far ----
:- goal(A,G), not plan(A,t,G).
