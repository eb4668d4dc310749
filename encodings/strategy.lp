% ==========================================================================
% strategy.lp -- who is replanned, and what is preferred
%
% Purpose: the choices and preferences of the conflict-resolution method
% (Atiq, Patoglu, Erdem, ICLP 2020).  The control sets the externals and
% assumptions; the encoding never changes between strategies.
%
% Input:
%   slot/4, at/3, done/2  from agent.lp;  collides/2, struck/2 from conflict.lp
%   hold(J,V,T)           plan version J
% Output:
%   replan(P)             slot P gets a new plan; otherwise it keeps the
%                         plan version J it is linked to by current(P,J)
% Externals:
%   current(P,J)          slot P's agent currently follows plan version J
%   penalize(P)           (min-change; step 3c with --keep current)
%                         replanning slot P costs 1
%   changes_only          (min-change's first call) the sum of costs is not
%                         minimised: only the changed agents are counted
%   limit(R,K)            (round R of step 3a) at most K slots replanned
%   query(T)              (plain MAPF, incmode's check) every replanned
%                         agent is at its goal from T on
% Weak constraints (priority: higher first):
%   @3 one per collision of a slot with a fixed plan (expansion step 3c)
%   @2 one per replanned existing agent (min-change; step 3c with --keep
%      current: one per existing agent of C that leaves its plan before
%      the event)
%   @1 one per time step before an agent's last arrival (sum of costs)
% ==========================================================================

#program base.
#external changes_only.

#program slot(p).

#defined member/2.
#external penalize(p).

% --- generate -------------------------------------------------------------
{ replan(p) } :- candidate(p).

% --- optimize -------------------------------------------------------------
:~ collides(p,T), soft. [1@3,slot(p),T]
:~ replan(p), penalize(p). [1@2,p]
:~ replan(p), slot(p,_,T0,TE), slot_goal(p,_), T = T0..TE, not done(p,T),
   not changes_only. [1@1,p,T]

#program hold(j).
:~ struck(j,T), soft. [1@3,hold(j),T]

#program keep(p,j).
% a slot that is not replanned follows its current plan version
#external current(p,j).
:- current(p,j), candidate(p), not replan(p),
   hold(j,V,T), slot(p,_,T0,TE), T0 <= T, T <= TE, not at(p,V,T).

#program budget(r,k).
% step 3a: replan at most k of the slots in the conflict set of round r
#external limit(r,k).
:- limit(r,k), #count{ P : replan(P), member(r,P) } > k.

#program check(t).
% plain MAPF: grow the horizon as in incmode; query(t) is an assumption
#external query(t).
:- query(t), replan(P), slot(P,_,T0,TE), T0 <= t, t <= TE, not done(P,t).
