% lesson6/crowd.lp -- eight agents on the grid of lesson 1, for chains.lp
grid(5,5).
obstacle((1,1)). obstacle((3,1)). obstacle((1,3)). obstacle((3,3)).
agent(1..8).
start(1,(0,0)). goal(1,(4,4)).
start(2,(4,0)). goal(2,(0,4)).
start(3,(2,0)). goal(3,(2,4)).
start(4,(0,2)). goal(4,(4,2)).
start(5,(4,4)). goal(5,(0,0)).
start(6,(0,4)). goal(6,(4,0)).
start(7,(2,4)). goal(7,(2,0)).
start(8,(4,2)). goal(8,(0,2)).
makespan(10).
