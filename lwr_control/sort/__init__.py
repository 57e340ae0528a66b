"""The sort task: several trash objects on the table, each swept into its class's collection point.

config.py the [sort] table; episodes.py the objects and their starts; planner.py which object is
next, aside.py the push that parts two objects in each other's way; teacher.py the forcing of each
sweep; task.py the episode's meaning; runner.py one episode, evaluation.py many (docs/sorting.md).
"""
