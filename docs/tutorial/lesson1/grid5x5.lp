% lesson1/grid5x5.lp -- three agents cross a 5x5 grid (makespan 8)
%
%          x=0  x=1  x=2  x=3  x=4        #   obstacle
%   y=0    S1    .   S3    .   S2         Sn  start of agent n
%   y=1     .    #    .    #    .         Gn  goal of agent n
%   y=2     .    .    .    .    .
%   y=3     .    #    .    #    .
%   y=4    G2    .   G3    .   G1
grid(5,5).
obstacle((1,1)). obstacle((3,1)). obstacle((1,3)). obstacle((3,3)).
agent(1..3).
start(1,(0,0)). goal(1,(4,4)).
start(2,(4,0)). goal(2,(0,4)).
start(3,(2,0)). goal(3,(2,4)).
makespan(8).
