"""The episode: a stepper (stepper.py) runs one control tick per step, a task (task.py) owns what
the episode means, hooks (hooks.py) attach faults, pushes, the recorder and the timers; the Stack
(stack.py) builds the robot-side pieces once and runs episodes on them."""
from .stack import (DATA_DIR, DEFAULT_CONVRNN_WEIGHTS, DEFAULT_TEACHER, DEFAULT_WEIGHTS, POLICIES, Stack,
                    default_weights, require_policy_files, run_episode)
from .stepper import Episode, Hook, Task, Tick
from .task import SweepTask

__all__ = ["DATA_DIR", "DEFAULT_CONVRNN_WEIGHTS", "DEFAULT_TEACHER", "DEFAULT_WEIGHTS", "POLICIES", "Episode",
           "Hook", "Stack", "SweepTask", "Task", "Tick", "default_weights", "require_policy_files", "run_episode"]
