% ==========================================================================
% lesson1/soc.lp -- exercise solution: the shortest plans (sum of costs)
%
% Purpose: add to encodings/reference/mapf.lp a preference for plans in
% which the agents arrive early: one unit of cost per agent and time step
% before it is at its goal for good.
% Input:  plan/3, planned/1, time/1 from encodings/reference/mapf.lp
% Internal:
%   done(A,T)   agent A is at its goal at T and stays there up to M
% ==========================================================================

% --- define ---------------------------------------------------------------
done(A,M) :- planned(A), goal(A,G), makespan(M), plan(A,M,G).
done(A,T) :- done(A,T+1), goal(A,G), plan(A,T,G).

% --- optimize ---------------------------------------------------------------
:~ planned(A), time(T), not done(A,T). [1@1,A,T]
