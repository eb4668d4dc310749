% lesson3/c-all.lp -- exercise solution: agents 1, 2 and 4 join the
% conflict set of the event in lesson5/event.lp (facts make externals true)
conflictSet(1;2;4).
