% lesson5/event.lp -- the event of instances/figure2.lp as facts: agents 5,
% 6 and 7 join and form the conflict set (facts make the externals of
% lesson3/dynamic.lp true, so no Python is needed)
joined(5;6;7).
conflictSet(5;6;7).
