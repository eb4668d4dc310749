% ==========================================================================
% reference/mapf.lp -- single-shot MAPF, seed style, for reading and testing
%
% Purpose: the whole problem in one readable program, as the seed encoding
% of Atiq, Patoglu and Erdem (ICLP 2020) states it: every agent without an
% existing plan walks from its start to its goal within the makespan; the
% agents with an existing plan (path/3) keep it; no two agents share a
% vertex at a time step or cross one edge at one step.  Conflicts are one
% #count each.  Plain ASP: runs with any clingo >= 5.6, without Python:
%
%     clingo encodings/reference/mapf.lp INSTANCE.lp
%
% This is the specification the production encodings (encodings/*.lp) are
% tested against: on small instances both accept exactly the same plans
% (tests/test_reference.py).  It is not meant to be fast.
%
% Input (README "Instance contract"; events are not read):
%   grid(W,H), obstacle(V), vertex(V), edge(U,V)   the graph
%   makespan(M)                                    time steps 0..M
%   agent(A), start(A,V), goal(A,V)                the agents
%   path(A,T,V)    an existing plan, kept as it is (after its last step the
%                  agent waits at its last vertex)
% Internal:
%   node(V), adj(U,V), time(T)   vertices, one-step moves, time steps
%   kept(A)                      agent A has an existing plan
%   planned(A)                   agent A is planned here
% Output:
%   plan(A,T,V)    agent A is at vertex V at time T (for every agent)
% ==========================================================================

#defined grid/2. #defined obstacle/1. #defined vertex/1. #defined edge/2.
#defined path/3.

% --- define: graph, time, who is planned ------------------------------------
node((X,Y)) :- grid(W,H), X = 0..W-1, Y = 0..H-1, not obstacle((X,Y)).
node(V)     :- vertex(V).

adj((X,Y),(X+DX,Y+DY)) :- node((X,Y)), node((X+DX,Y+DY)), grid(_,_),
                          (DX,DY) = ((1,0);(-1,0);(0,1);(0,-1)).
adj(U,V)    :- edge(U,V), node(U), node(V), U != V.

time(0..M)  :- makespan(M).

kept(A)     :- path(A,_,_).
planned(A)  :- agent(A), not kept(A).

% --- generate: each planned agent waits or moves at every step --------------
plan(A,0,V) :- planned(A), start(A,V).
1 { plan(A,T,V) ; plan(A,T,U) : adj(V,U) } 1 :- planned(A), plan(A,T-1,V),
                                               time(T).

% --- define: the existing plans ---------------------------------------------
plan(A,T,V) :- path(A,T,V).
plan(A,T,V) :- kept(A), plan(A,T-1,V), time(T), not path(A,T,_).

% --- test -------------------------------------------------------------------
% every planned agent is at its goal at the makespan
:- planned(A), goal(A,G), makespan(M), not plan(A,M,G).
% vertex conflict: two agents on one vertex at one time step
:- node(V), time(T), #count{ A : plan(A,T,V) } > 1.
% swap conflict: two agents cross the edge {U,V} at step T (crossing it
% twice in the same direction is a vertex conflict already)
:- adj(U,V), U < V, time(T), T > 0,
   #count{ A : plan(A,T-1,U), plan(A,T,V) ; A : plan(A,T-1,V), plan(A,T,U) } > 1.

% --- display ----------------------------------------------------------------
#show plan/3.
