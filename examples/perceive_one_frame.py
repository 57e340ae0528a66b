"""Perception: render one camera frame of the simulated table and let the shipped CNN find the marker.

    python examples/perceive_one_frame.py
"""
from lwr_control.world import SweepWorld
from perception import load_model, to_normalized
from perception.inference import to_px200

world = SweepWorld("marker")
world.place_trash((0.56, 0.0))                 # on the table, in the start region (world x, y in m)
frame = world.render()                         # 480x640x3 uint8 RGB, the calibrated camera
true_px = to_px200(to_normalized(world.project(world.trash_position())))  # pixels of a 200x200 frame

model = load_model()                           # the shipped marker CNN (perception/data/cnn_marker.npz)
out = model.predict(frame, s=1.0)              # s: the movement's clock, 1 at the start
print(f"true position, pixels of a 200x200 frame: {true_px[0]:.1f}, {true_px[1]:.1f}")
print(f"predicted, pixels of a 200x200 frame: {out.uv_px[0]:.1f}, {out.uv_px[1]:.1f}; confidence {out.confidence:.2f}")
print("forcing terms F1-F3 at s = 1:", [round(float(f), 3) for f in out.forcing])
world.close()
