% lesson2/corridor.lp -- the corridor of lesson 1 with makespan 12, for dmapf
% (dmapf needs a makespan; it looks for the smallest horizon up to it)
%
%          x=0  x=1  x=2  x=3  x=4
%   y=0    S1    .    .    .   S2        G1 = (4,0), G2 = (0,0)
%   y=1     #    #    .    #    #        (2,1) is the only place to pass
grid(5,2).
obstacle((0,1)). obstacle((1,1)). obstacle((3,1)). obstacle((4,1)).
agent(1;2).
start(1,(0,0)). goal(1,(4,0)).
start(2,(4,0)). goal(2,(0,0)).
makespan(12).
