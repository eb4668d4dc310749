% lesson4/at-most-2.lp -- exercise solution: at most two existing agents
% are replanned (a fact makes the external limit(2) of subset.lp true)
limit(2).
