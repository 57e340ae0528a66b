"""One closed-loop episode: camera -> CNN -> DMP -> IK -> safety gate -> MuJoCo, with a push of the trash.

    python examples/one_episode.py
"""
from lwr_control.episode.stack import Stack
from lwr_control.events import Disturbance

stack = Stack()                                       # IK, home pose, teacher, worlds: built once
start = stack.layout.region_point(0.4, 0.6)           # relative place in the start region -> world x, y
push = Disturbance(t=1.5, dx=0.03, dy=0.02)           # a person moves the trash 3 cm, 2 cm at 1.5 s
summary = stack.run("cnn", "marker", start, disturbances=[push])
print({k: summary[k] for k in ("success", "stop_reason", "violations")})
print(f"trash from {[round(v, 3) for v in summary['trash_start']]} to {[round(v, 3) for v in summary['trash_final']]}")
stack.close()
