"""Control side of the sweeping stack: the LWR 4+ model, IK, the simulated world and the launcher."""
import os

# Rendering is headless everywhere this stack runs; EGL (Mesa's software renderer) is the backend
# that works on these machines. Set before mujoco/dm_control are first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
