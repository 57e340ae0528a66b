"""Control side of the sweeping stack: the LWR 4+ model, IK, the simulated world and the launcher."""
import os

# Rendering is headless everywhere this stack runs; EGL (Mesa's software renderer) is the backend
# that works on these machines. Set before mujoco/dm_control are first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
# One rasterizer thread: with frames rendered while the loop runs (frame_pipeline.py), Mesa's
# default of one thread per core took the control loop's core too (real-time factor 1.8; 2.2-2.3
# with one thread, measured on the 2-core machine).
os.environ.setdefault("LP_NUM_THREADS", "1")
