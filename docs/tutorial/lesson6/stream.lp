% lesson6/stream.lp -- events over time on the grid of lesson 1
%
%          x=0  x=1  x=2  x=3  x=4     (agents 1 and 2 follow path/3)
%   y=0    S1    .    .    .   S2       agents 1 and 2 start at t=0,
%   y=1     .    #    .    #    .       agent 3 joins at t=2 at (0,2),
%   y=2    S3    .    .    .   G3       X = (4,3) is blocked at t=5
%   y=3     .    #    .    #    X       (unusable from t=6 on)
%   y=4    G2    .    .    .   G1
grid(5,5).
obstacle((1,1)). obstacle((3,1)). obstacle((1,3)). obstacle((3,3)).
agent(1..3).
start(1,(0,0)). goal(1,(4,4)).
start(2,(4,0)). goal(2,(0,4)).
start(3,(0,2)). goal(3,(4,2)). join(3,2).
% the plans being executed (so the lesson does not depend on which first
% plan a solver version happens to find)
path(1,0,(0,0)). path(1,1,(1,0)). path(1,2,(2,0)). path(1,3,(3,0)). path(1,4,(4,0)).
path(1,5,(4,1)). path(1,6,(4,2)). path(1,7,(4,3)). path(1,8,(4,4)).
path(2,0,(4,0)). path(2,1,(4,1)). path(2,2,(4,2)). path(2,3,(4,3)). path(2,4,(4,4)).
path(2,5,(3,4)). path(2,6,(2,4)). path(2,7,(1,4)). path(2,8,(0,4)).
block((4,3),5).
makespan(14).
