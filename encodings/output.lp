% ==========================================================================
% output.lp -- what a model shows
%
% Purpose: the #show layer, kept apart from the logic (asprilo style).
% Input:
%   at/3, replan/1  read by control.py from every model of a solve call
%   hit/3, hit_h/3  the collisions of step 3c (conflict.lp), read likewise
%   plan(A,T,V)     the final plans, added by control.py as facts of the
%                   part `final` for the last model that `clingo main.lp`
%                   prints; status/1, changed/1 and metric/2 likewise
% Output: the shown atoms.
% ==========================================================================

#defined plan/3. #defined status/1. #defined changed/1. #defined unplaced/1.
#defined metric/2. #defined at/3. #defined replan/1.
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
#show metric/2.
