% ==========================================================================
% retime.lp -- the retime tier: delay agents along their own routes
%
% Purpose: resolve an event's conflicts by changing only *when* some
% existing agents move, never *where* (clingo-dl, ASP modulo difference
% logic).  The retimed agents A keep the route of their current plan from
% the event time T0 on: the distinct consecutive vertices route[0..L].
% Their timing is the integer difference-logic variable
%   arr(E,A,I)   the time A arrives at route position I (arr(E,A,0) = T0);
%                arr(E,A,L+1) is the virtual departure from the last
%                vertex: TE+1 when A stays there up to the end TE of its
%                presence, arr(E,A,L)+1 when A vanishes on arrival.
% A occupies route[I] during arr(E,A,I) .. arr(E,A,I+1)-1.  The new agents
% of the event are planned at the same time in the Boolean encoding
% (agent.lp; their slots are candidates, conflicts with the fixed plans
% through conflict.lp); the plans of all other agents stay fixed.
%
% control.py (via dmapf/retime.py) grounds retime(e) once per event e,
% after tentative plans of the new agents named the agents to retime, and
% loads this file through clingo-dl's rewrite_ast, so &diff atoms are
% theory atoms.  Difference atoms in rule heads are enforced when derived;
% in rule bodies they are strict (true iff the difference holds), so an
% integrity constraint with two body atoms forbids a conjunction of two
% differences.  The zero variable 0 anchors constants.
%
% Input (facts written by dmapf/retime.py for event e):
%   event_time(E,T0)       the event happens at T0
%   visit(E,A,I,V)         route position I of retimed agent A is vertex V
%   route_end(E,A,L,TE)    A's route ends at position L; A is present to TE
%   vanishes(E,A)          A leaves the map when it reaches its last vertex
%   was(E,A,I,W)           A's current plan arrives at position I at W
%   new_slot(E,P)          slot P (agent.lp) plans a new agent of event E
%   stay(E,V,Lo,Hi)        a fixed plan occupies V during Lo..Hi (>= T0)
%   fixed_move(E,U,V,T)    a fixed plan moves from U to V at step T, where a
%                          retimed route moves from V to U
%   blocked_since(E,V,TB)  no plan may be on V after TB
%   hold_until(E,A,TD)     a delay holds A on route[0] through TD
%   at/3                   from agent.lp
% Internal:
%   span(E,A,I,Early,Late) A can be on route[I] only within Early..Late
%   share(E,A1,I,A2,K)     retimed A1 < A2 may meet on the vertex of A1's
%                          position I and A2's position K
%   first(E,A1,I,A2,K)     (choice) A1 leaves that vertex before A2 enters
%                          it; otherwise A2 leaves before A1 enters
%   shifted(E,A,I)         A arrives at position I at another time than
%                          its current plan does
% Output:
%   arr(E,A,I)             (difference-logic variables) the new timing
%   late(E,A,D)            A arrives at its last vertex D or more steps
%                          later than its current plan does
% Externals:
%   retiming(E)            the retime solve of event E runs; released
%                          after it, which switches the whole part off
% Weak constraints (strategy.lp has @3..@1):
%   @1 one per step of delay of a retimed agent (adds to the new agents'
%      sum of costs of strategy.lp: the sum of costs of everyone)
%   @0 one per arrival moved in time (keep unaffected timings as they are)
% ==========================================================================

#program retime(e).

#defined event_time/2. #defined visit/4. #defined route_end/4.
#defined vanishes/2. #defined was/4. #defined new_slot/2. #defined stay/4.
#defined fixed_move/4. #defined blocked_since/3. #defined at/3.
#defined hold_until/3.
#defined late/3.

#external retiming(e).

% --- define ---------------------------------------------------------------
% one step per move from T0: A is on route[I] no earlier than T0+I, and it
% must leave it early enough to make the remaining L-I moves by TE
span(e,A,I,T0+I,TE-L+I) :- visit(e,A,I,_), event_time(e,T0), route_end(e,A,L,TE).

% the executed prefix: A stands on route[0] at T0
&diff{ arr(e,A,0) - 0 } <= T0 :- retiming(e), visit(e,A,0,_), event_time(e,T0).
&diff{ 0 - arr(e,A,0) } <= B  :- retiming(e), visit(e,A,0,_), event_time(e,T0), B = -T0.

% a delay holds A on route[0] through TD: it arrives at route[1] after TD
&diff{ 0 - arr(e,A,1) } <= B :- retiming(e), hold_until(e,A,TD), visit(e,A,1,_), B = -(TD+1).

% at least one step per move (position L to L+1: the departure)
&diff{ arr(e,A,I) - arr(e,A,I1) } <= -1 :- retiming(e), visit(e,A,I,_), I1 = I+1.

% staying: the last vertex is occupied up to TE (so arr(e,A,L) <= TE)
&diff{ arr(e,A,I1) - 0 } <= B :- retiming(e), route_end(e,A,L,TE), not vanishes(e,A),
                                 I1 = L+1, B = TE+1.
&diff{ 0 - arr(e,A,I1) } <= B :- retiming(e), route_end(e,A,L,TE), not vanishes(e,A),
                                 I1 = L+1, B = -(TE+1).
% vanishing: on the last vertex for one step only, arriving by TE
&diff{ arr(e,A,I1) - arr(e,A,L) } <= 1 :- retiming(e), route_end(e,A,L,_), vanishes(e,A),
                                          I1 = L+1.
&diff{ arr(e,A,L) - 0 } <= TE :- retiming(e), route_end(e,A,L,TE), vanishes(e,A).

% two retimed agents on one vertex, with spans that overlap or touch
share(e,A1,I,A2,K) :- visit(e,A1,I,V), visit(e,A2,K,V), A1 < A2,
                      span(e,A1,I,Early1,Late1), span(e,A2,K,Early2,Late2),
                      Early1 <= Late2+1, Early2 <= Late1+1.

% the preferences: delay at the last vertex, and arrivals moved in time
late(e,A,D) :- retiming(e), route_end(e,A,L,TE), was(e,A,L,W), D = 1..TE-W,
               B = -(W+D), &diff{ 0 - arr(e,A,L) } <= B.
shifted(e,A,I) :- retiming(e), was(e,A,I,W), I > 0, B = W-1, &diff{ arr(e,A,I) - 0 } <= B.
shifted(e,A,I) :- retiming(e), was(e,A,I,W), I > 0, B = -(W+1), &diff{ 0 - arr(e,A,I) } <= B.

% --- generate -------------------------------------------------------------
% who passes first: the occupancy intervals on a shared vertex are apart
{ first(e,A1,I,A2,K) } :- retiming(e), share(e,A1,I,A2,K).
&diff{ arr(e,A1,I1) - arr(e,A2,K) } <= 0 :- first(e,A1,I,A2,K), I1 = I+1.
&diff{ arr(e,A2,K1) - arr(e,A1,I) } <= 0 :- retiming(e), share(e,A1,I,A2,K),
                                            not first(e,A1,I,A2,K), K1 = K+1.

% --- test -----------------------------------------------------------------
% Swaps of two retimed agents.  Say A1 moves X -> Y (positions I, I+1) and
% A2 moves Y -> X (positions K, K+1).  A swap at step S (both arrivals at
% S) keeps the intervals apart on X and on Y, so the vertex rule above
% allows it, with A1 first on X and A2 first on Y.  Conversely A1 first on
% X and A2 first on Y mean arr(A1,I+1) <= arr(A2,K+1) <= arr(A1,I+1): a
% swap.  The other mixed order (A2 first on X, A1 first on Y) is
% infeasible: arr(A2,K+2) <= arr(A1,I) < arr(A1,I+2) <= arr(A2,K).  So the
% orders on X and Y must agree, and that excludes exactly the swaps (the
% spans of a swap touch on X and on Y, so both share/5 atoms exist).
:- first(e,A1,I,A2,K1), share(e,A1,I1,A2,K), not first(e,A1,I1,A2,K),
   I1 = I+1, K1 = K+1.

% a retimed agent avoids the stays of the fixed plans on its route:
% no arr(I) <= Hi and arr(I+1)-1 >= Lo
:- retiming(e), visit(e,A,I,V), stay(e,V,Lo,Hi), span(e,A,I,Early,Late),
   Lo <= Late, Early <= Hi, I1 = I+1, B = -(Lo+1),
   &diff{ arr(e,A,I) - 0 } <= Hi, &diff{ 0 - arr(e,A,I1) } <= B.
% ... and does not swap with a fixed plan: it must not enter U from V at
% the step T the fixed plan enters V from U
:- retiming(e), visit(e,A,I,V), visit(e,A,I1,U), I1 = I+1, fixed_move(e,U,V,T),
   span(e,A,I1,Early,Late), Early <= T, T <= Late, B = -T,
   &diff{ arr(e,A,I1) - 0 } <= T, &diff{ 0 - arr(e,A,I1) } <= B.
% ... nor stays on a blocked vertex after its block time
&diff{ arr(e,A,I1) - 0 } <= B :- retiming(e), visit(e,A,I,V), blocked_since(e,V,TB),
                                 I1 = I+1, B = TB+1.

% a new agent at V at T meets no retimed agent there:
% no arr(I) <= T and arr(I+1)-1 >= T
:- retiming(e), new_slot(e,P), at(P,V,T), visit(e,A,I,V), span(e,A,I,Early,Late),
   Early <= T, T <= Late, I1 = I+1, B = -(T+1),
   &diff{ arr(e,A,I) - 0 } <= T, &diff{ 0 - arr(e,A,I1) } <= B.
% Swaps of a new agent and a retimed agent are not vertex conflicts (each
% leaves the vertex the other enters at the same step), so they are ruled
% out here: the new agent moves V -> U at T while A arrives at V from U at T
% (at V at T-1 and at U != V at T: a slot does so only along the edge).
:- retiming(e), new_slot(e,P), visit(e,A,I,U), visit(e,A,I1,V), I1 = I+1,
   at(P,U,T), at(P,V,T-1),
   span(e,A,I1,Early,Late), Early <= T, T <= Late, B = -T,
   &diff{ arr(e,A,I1) - 0 } <= T, &diff{ 0 - arr(e,A,I1) } <= B.

% --- optimize -------------------------------------------------------------
:~ late(e,A,D). [1@1,late(e,A,D)]
:~ shifted(e,A,I). [1@0,shifted(e,A,I)]

#show late/3.
