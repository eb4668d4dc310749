% lesson6/stream.lp -- events over time on the grid of lesson 1
%
%          x=0  x=1  x=2  x=3  x=4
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
block((4,3),5).
makespan(14).
