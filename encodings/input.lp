% ==========================================================================
% input.lp -- the instance contract as seen by the encodings
%
% Purpose: derive the graph every other part uses from the instance facts.
%
% Input (instance facts, see README "Instance contract"):
%   grid(W,H)       W x H grid, vertices (X,Y), X column, Y row, 4-connected
%   obstacle(V)     a grid cell that is not a vertex
%   vertex(V)       an explicit vertex (graph instances)
%   edge(U,V)       a directed edge U -> V (list both directions)
%   makespan(M)     time steps are 0..M
%   agent/1, start/2, goal/2, path/3, join/2, leave/2, block/2, retarget/3
%                   read by control.py (windows, plan versions, events)
% Output (internal to the encodings):
%   node(V)         V is a vertex of the graph
%   adj(U,V)        one step leads from U to V (U != V)
%   lattice         a grid: the neighbours of (X,Y) are (X+-1,Y) and
%                   (X,Y+-1), read by arithmetic (dmapf refuses vertex/1
%                   and edge/2 beside grid/2, so a grid has no other edge)
%   graph           otherwise: the neighbours are read from adj/2
% Externals:
%   soft            true in the expansion step: collisions with fixed plans
%                   become weak constraints instead of hard ones
% ==========================================================================

#program base.

% instance predicates that an instance may leave out
#defined vertex/1. #defined edge/2. #defined grid/2. #defined obstacle/1.

% --- define ---------------------------------------------------------------
node((X,Y))  :- grid(W,H), X = 0..W-1, Y = 0..H-1, not obstacle((X,Y)).
node(V)      :- vertex(V).

% one rule per direction: with the direction as a variable (a pool or a
% step/2 fact) gringo joined node/1 with node/1 before binding it, which is
% quadratic in the cells (6.3 s instead of 0.04 s on a 161x63 map, measured)
adj((X,Y),(X+1,Y)) :- node((X,Y)), node((X+1,Y)), grid(_,_).
adj((X,Y),(X-1,Y)) :- node((X,Y)), node((X-1,Y)), grid(_,_).
adj((X,Y),(X,Y+1)) :- node((X,Y)), node((X,Y+1)), grid(_,_).
adj((X,Y),(X,Y-1)) :- node((X,Y)), node((X,Y-1)), grid(_,_).
adj(U,V)     :- edge(U,V), node(U), node(V), U != V.
lattice      :- grid(_,_).
graph        :- not lattice.

% --- externals ------------------------------------------------------------
#external soft.
