% ==========================================================================
% lesson3/dynamic.lp -- a changing team: new agents and the conflict set
%
% Purpose: the planning program of one event, grounded once and switched
% by external atoms.  Existing agents (those with path/3) execute their
% plans; new agents join at time 0; the agents in the conflict set may get
% new plans, all other plans stay as they are.  Plain ASP; the Python main
% in main.lp (or clingo's defaults: every external false) decides.  The
% conflicts are tested in conflicts.lp, apart, so that lesson 5 can make
% some of them soft.
%
% Input (README "Instance contract"; the event is at time 0):
%   grid/2, obstacle/1, makespan/1, agent/1, start/2, goal/2
%   path(A,T,V)      the existing plan of agent A
% Externals:
%   joined(A)        new agent A (no path/3) has joined the team
%   conflictSet(A)   agent A is in the conflict set C: it may be replanned
% Internal:
%   node/1, adj/2, time/1   the graph and the time steps
%   existing(A)      A has an existing plan
%   present(A)       A is on the map
% Output:
%   replan(A)        (choice) agent A of C gets a new plan; a new agent is
%                    always planned, so it must be in C
%   nonConflictSet(A)  A is present and not in C: its plan is fixed
%   plan(A,T,V)      agent A is at V at time T
%   changed(A)       existing agent A got a plan that differs from path/3
% ==========================================================================

#defined obstacle/1. #defined path/3.

% --- define: graph and time ------------------------------------------------
node((X,Y)) :- grid(W,H), X = 0..W-1, Y = 0..H-1, not obstacle((X,Y)).
adj((X,Y),(X+DX,Y+DY)) :- node((X,Y)), node((X+DX,Y+DY)),
                          (DX,DY) = ((1,0);(-1,0);(0,1);(0,-1)).
time(0..M) :- makespan(M).

existing(A) :- path(A,_,_).

% --- externals -------------------------------------------------------------
#external joined(A) : agent(A), not existing(A).
#external conflictSet(A) : agent(A).

% --- define: who is where --------------------------------------------------
present(A) :- existing(A).
present(A) :- joined(A).
nonConflictSet(A) :- present(A), not conflictSet(A).

% --- generate --------------------------------------------------------------
{ replan(A) } :- conflictSet(A), existing(A).
replan(A) :- conflictSet(A), joined(A).
:- joined(A), not conflictSet(A).

plan(A,0,V) :- replan(A), start(A,V).
1 { plan(A,T,V) ; plan(A,T,U) : adj(V,U) } 1 :- replan(A), plan(A,T-1,V),
                                               time(T).

% --- define: kept plans (a path that ends early waits at its last vertex) --
plan(A,T,V) :- present(A), not replan(A), path(A,T,V).
plan(A,T,V) :- present(A), not replan(A), plan(A,T-1,V), time(T),
               not path(A,T,_).

changed(A) :- replan(A), existing(A), path(A,T,V), not plan(A,T,V).

% --- display ---------------------------------------------------------------
#show changed/1.
