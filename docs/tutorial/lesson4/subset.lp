% ==========================================================================
% lesson4/subset.lp -- the subset step: how many agents of C must change?
%
% Purpose: on top of lesson3/dynamic.lp, bound the number of replanned
% existing agents by an external limit(K), so that one solve call with the
% assumption limit(K) asks "is there a subset S of C with |S| <= K whose
% replanning resolves all conflicts?" -- the solver chooses *which* agents.
% Input:  as lesson3/dynamic.lp (replan/1, existing/1 come from there)
%         and lesson3/conflicts.lp
% Externals:
%   limit(K)   at most K existing agents are replanned (K = 0..#agents)
% ==========================================================================

#include "../lesson3/dynamic.lp".
#include "../lesson3/conflicts.lp".

% --- externals -------------------------------------------------------------
#external limit(K) : K = 0..N, N = #count{ A : agent(A) }.

% --- test ------------------------------------------------------------------
:- limit(K), #count{ A : replan(A), existing(A) } > K.
