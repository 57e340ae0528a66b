"""The sort task: several trash objects on the table, each swept into its class's collection point.

config.py the [sort] table; episodes.py the objects and their starts; planner.py which object is
next, aside.py the push that parts two objects in each other's way; teacher.py the forcing of each
sweep, wrist.py which way the blade turns on its way; task.py the episode's meaning; camera_policy.py
the sweeps driven by what the camera sees; random_push.py a person's pushes; runner.py one episode,
evaluation.py many; detector_data.py the object detector's training frames (docs/sorting.md).
"""
