% lesson6/leave.lp -- exercise solution: agent 2 leaves the map after t=8
leave(2,8).
