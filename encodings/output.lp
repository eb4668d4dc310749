% ==========================================================================
% output.lp -- what a model shows
%
% Purpose: the #show layer, kept apart from the logic (asprilo style).
% Input:
%   at/3, replan/1  read by control.py from every model of a solve call
%   hit/3, hit_h/3  the collisions of step 3c (conflict.lp), read likewise
%   plan(A,T,V)     the final plans, added by dmapf.app as facts of the
%                   part `final` for the last model that `clingo main.lp`
%                   prints; every other fact of the result contract likewise
% Output: the shown atoms.
% ==========================================================================

#defined plan/3. #defined status/1. #defined changed/1. #defined unplaced/1.
#defined unreachable/1. #defined stopped/1. #defined entered/2. #defined event_result/4.
#defined metric/2. #defined meta/2. #defined at/3. #defined replan/1.
#defined hit/3. #defined hit_h/3.

#show.
#show at/3.
#show replan/1.
#show hit/3.
#show hit_h/3.
#show plan/3.
#show status/1.
#show changed/1.
#show unplaced/1.
#show unreachable/1.
#show stopped/1.
#show entered/2.
#show event_result/4.
#show metric/2.
#show meta/2.
