"""The simulated sweeping world: build it once, reset it per episode, step it per control tick."""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from perception import imaging

from ..robot import LWR_URDF
from . import distractors
from .arena import build_arena, crop_camera_name
from .arm import Arm, ArmGains
from .camera import Camera, Crop
from .base_marker import BaseMarker
from .dustpan import Dustpan
from .frames import FrameRenderer, Shot
from .hand import Hand
from .layout import Layout
from .scenery import Scenery
from .trash import Trash, trash_spec

BLOCKED_DAMPING = 1e5  # N m s / rad: A1's 176 N m drive then turns it at 2 mrad/s at most


class SweepWorld:
    """Table, LWR 4+ with sweeper, dustpan, base marker, one trash object, the fixed camera and the
    scenery's look (table texture, lights, camera offset, image effects, distractors).

    Joint position control: `step(q, v)` sets the PD targets (with velocity feed-forward) and
    advances the physics by one control tick of `control_dt` (an integer number of physics steps).
    """

    def __init__(self, object_name: str = "marker", layout: Layout = Layout(), camera: Camera = Camera(),
                 timestep: float = 0.002, control_dt: float = 0.002, urdf: str | Path = LWR_URDF,
                 gains: ArmGains = ArmGains(), scenery: Scenery = Scenery()):
        """`camera` is the calibrated camera; the world's (`self.camera`, what the frames show and
        `project` maps to) is it moved by the scenery's offset and focal scale."""
        if not (timestep > 0 and control_dt > 0):
            raise ValueError(f"timestep and control_dt must be positive, got {timestep} and {control_dt}")
        n_sub = control_dt / timestep
        if abs(n_sub - round(n_sub)) > 1e-9 or round(n_sub) < 1:
            raise ValueError(f"control_dt ({control_dt}) must be a whole multiple of timestep ({timestep})")
        self.n_substeps = int(round(n_sub))
        self.control_dt = control_dt
        self.layout, self.scenery, self.camera = layout, scenery, scenery.camera(camera)
        self.spec = trash_spec(object_name)

        root = build_arena(layout, self.camera, timestep, scenery)
        self.arm = Arm(urdf, gains)
        root.attach(self.arm.mjcf_model)
        self._attach_fixtures(root)
        self.base_marker = BaseMarker()
        root.attach(self.base_marker.mjcf_model())
        if scenery.distractors:
            root.attach(distractors.mjcf_model(scenery.distractors))
        self.trash = Trash(self.spec)
        frame = root.attach(self.trash.mjcf_model)
        trash_joint = frame.add("freejoint", name="trash")
        self.hand = Hand()  # a person's hand (--push-style hand), parked out of view until it pushes
        self.hand.attach_to(root, self.trash.body)
        self.mjcf_model = root
        self.physics = mjcf.Physics.from_mjcf_model(root)
        self._model, self._data = self.physics.model.ptr, self.physics.data.ptr

        bind = self.physics.bind
        self._arm_qpos = np.array(bind(self.arm.joints).qposadr)
        self._arm_dof = np.array(bind(self.arm.joints).dofadr)
        self._trash_qpos = int(bind(trash_joint).qposadr)
        self._trash_dof = int(bind(trash_joint).dofadr)
        self._tool_body = int(bind(self.arm.tool).element_id)
        self._trash_body = int(bind(self.trash.body).element_id)
        self._camera_id = int(bind(root.find("camera", self.camera.name)).element_id)
        self._crop_camera_id = int(bind(root.find("camera", crop_camera_name(self.camera))).element_id)
        self._crop: Crop | None = None       # the crop the crop camera is set to
        self._shot: tuple[bool, Crop | None] | None = None   # what the last capture took
        self._trash_geoms = np.array(bind(self.trash.body.find_all("geom")).element_id)
        self._arm_damping = self._model.dof_damping[self._arm_dof].copy()
        self._renderer = None
        self._effects_rng, self._crop_effects_rng = self._new_effects_rngs()
        shape = (self.camera.height, self.camera.width, 3)
        self.noise_seed = [scenery.seed, 31]   # of the noise pool, which a compact dataset records
        self._noise = imaging.noise_pool(shape, np.random.default_rng(self.noise_seed)) if scenery.effects.noise else None
        self.exposure: imaging.Exposure | None = None   # the last frame's, as `collect` took it
        self.hand.bind(self.physics, self.arm)

    def _attach_fixtures(self, root) -> None:
        """The dustpan at G. A world of several objects and collection points attaches its own here
        (sort_world.py), before the trash of this class is compiled with them."""
        root.attach(Dustpan(self.layout).mjcf_model)

    # --- episode -----------------------------------------------------------------------------
    def reset(self, q0, trash_xy, trash_yaw: float = 0.0) -> None:
        """Arm at rest at q0, trash at rest at (x, y) on the table, time 0."""
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (len(self._arm_qpos),) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be {len(self._arm_qpos)} finite joint angles, got {q0!r}")
        self.physics.reset()
        self._effects_rng, self._crop_effects_rng = self._new_effects_rngs()
        self._model.dof_damping[self._arm_dof] = self._arm_damping  # a joint blocked last episode works again
        self._data.qpos[self._arm_qpos] = q0
        self._data.ctrl[:] = Arm.command(q0, np.zeros_like(q0))
        self.place_trash(trash_xy, trash_yaw)

    def place_trash(self, xy, yaw: float = 0.0, upside_down: bool = False) -> None:
        """Put the trash at rest at (x, y) with heading yaw (a person placing or moving it), turned
        over (half a turn about its own x axis) if `upside_down`."""
        x, y = (float(c) for c in np.asarray(xy, dtype=float).reshape(2))
        r = self.spec.footprint_radius()
        if not (np.isfinite(x) and np.isfinite(y)) or not self.layout.on_table(x, y, margin=r):
            lo, hi = self.layout.table_min, self.layout.table_max
            raise ValueError(f"trash position ({x:.3f}, {y:.3f}) m is off the table "
                             f"(x in [{lo[0] + r:.3f}, {hi[0] - r:.3f}], y in [{lo[1] + r:.3f}, {hi[1] - r:.3f}])")
        a = self._trash_qpos
        self._data.qpos[a:a + 3] = (x, y, self.spec.half_height + 1e-4)
        c, s = np.cos(yaw / 2), np.sin(yaw / 2)
        self._data.qpos[a + 3:a + 7] = (0.0, c, s, 0.0) if upside_down else (c, 0.0, 0.0, s)
        self._data.qvel[self._trash_dof:self._trash_dof + 6] = 0.0
        mujoco.mj_forward(self._model, self._data)

    def move_trash(self, dx: float, dy: float) -> None:
        """Displace the trash by (dx, dy), as a person's hand would, keeping its heading."""
        x, y = self.trash_position()[:2]
        q = self._data.qpos[self._trash_qpos + 3:self._trash_qpos + 7]
        self.place_trash((x + dx, y + dy), 2 * np.arctan2(q[3], q[0]))

    def block_joint(self, index: int) -> None:
        """Seize arm joint `index` until the next reset (a failed drive, an arm caught by something):
        a viscous damping that the drive's force range cannot overcome."""
        self._model.dof_damping[self._arm_dof[index]] = BLOCKED_DAMPING

    def step(self, q_cmd, v_cmd=None) -> None:
        q_cmd = np.asarray(q_cmd, dtype=float)
        v_cmd = np.zeros_like(q_cmd) if v_cmd is None else np.asarray(v_cmd, dtype=float)
        self._data.ctrl[:] = Arm.command(q_cmd, v_cmd)
        mujoco.mj_step(self._model, self._data, nstep=self.n_substeps)

    # --- state -------------------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        return self._data.qpos[self._arm_qpos].copy()

    @property
    def v(self) -> np.ndarray:
        return self._data.qvel[self._arm_dof].copy()

    def tool_pose(self) -> np.ndarray:
        """4x4 pose of the tool frame as simulated."""
        T = np.eye(4)
        T[:3, :3] = self._data.xmat[self._tool_body].reshape(3, 3)
        T[:3, 3] = self._data.xpos[self._tool_body]
        return T

    def trash_position(self) -> np.ndarray:
        return self._data.xpos[self._trash_body].copy()

    def trash_in_dustpan(self) -> bool:
        """Success as the physics judges it: the trash's centre inside the dustpan's footprint."""
        x, y, _ = self.trash_position()
        return self.layout.in_dustpan(x, y)

    # --- camera ------------------------------------------------------------------------------
    def render(self, with_trash: bool = True, crop: Crop | None = None) -> np.ndarray:
        """The camera frame, HxWx3 uint8, or with `crop` that crop of it rendered on its own;
        `with_trash=False` renders the scene without the trash."""
        self.capture(with_trash, frame=crop is None, crop=crop)
        shot = self.collect()
        return shot.frame if crop is None else shot.crop

    def capture(self, with_trash: bool = True, frame: bool = True, crop: Crop | None = None) -> None:
        """Take the camera frame of this instant and/or a crop of it rendered on its own (camera.py);
        their pixels come from `collect` (see frames.py)."""
        views = [(self._camera_id, self.camera.height, self.camera.width, 0)] if frame else []
        if crop is not None:  # beside the frame, taken or not: the rasterizer's pixels depend on the place
            self._set_crop(crop)
            views.append((self._crop_camera_id, crop.resolution, crop.resolution, self.camera.width))
        if not views:
            raise ValueError("SweepWorld.capture: neither the frame nor a crop asked for")
        if self._renderer is None:
            self._renderer = FrameRenderer(self._model, self._model.vis.global_.offheight,
                                           self._model.vis.global_.offwidth)
        hidden = self._hidden_geoms(with_trash)
        rgba = self.physics.model.geom_rgba
        seen = rgba[hidden]   # a copy: indexed by an array
        rgba[hidden, 3] = 0.0   # MuJoCo leaves a fully transparent geom out of the scene
        try:
            self._renderer.capture(self._data, views)
        finally:
            rgba[hidden] = seen
        self._shot = (frame, crop)

    def _hidden_geoms(self, with_trash: bool) -> np.ndarray:
        """The geoms a capture leaves out: the trash unless `with_trash`, and the hand while it is parked
        under the table, which hides it from the camera anyway: not drawing it changes no pixel and
        saves its vertex work (about a sixth of the crop's draw, docs/scaling.md)."""
        parts = ([] if with_trash else [self._trash_geoms]) + ([self.hand.geoms] if self.hand.parked else [])
        return np.concatenate(parts) if parts else np.empty(0, dtype=int)

    def collect(self) -> Shot:
        """The frame and/or crop of the last `capture`, HxWx3 uint8, with the scenery's image effects
        (on the crop at its scale: blur and noise in its pixels, from a generator of its own)."""
        if self._renderer is None or self._shot is None:
            raise RuntimeError("SweepWorld.collect: no frame captured")
        (frame, crop), self._shot = self._shot, None
        images = self._renderer.collect()
        effects = self.scenery.effects
        image = None
        if frame:
            self.exposure = imaging.expose(images.pop(0), effects, self._effects_rng, self._noise)
            image = self.exposure.delivered
        if crop is None:
            return Shot(image, None)
        crop_effects = effects.scaled(crop.scale)
        return Shot(image, imaging.expose(images.pop(0), crop_effects, self._crop_effects_rng, self._noise).delivered)

    def _set_crop(self, crop: Crop) -> None:
        """Point the crop camera at `crop` (its intrinsics in the compiled model; cheap, done when it changes)."""
        if crop != self._crop:
            i = self._crop_camera_id
            self._model.cam_intrinsic[i] = self.camera.crop_intrinsics(crop)
            self._model.cam_sensorsize[i] = crop.resolution
            self._model.cam_resolution[i] = crop.resolution
            self._crop = crop

    def _new_effects_rngs(self) -> tuple[np.random.Generator, np.random.Generator]:
        """The image effects' generators of the frame and of the crop, afresh at every reset: a
        scenery's episode repeats bit for bit, with or without the other view."""
        return np.random.default_rng([self.scenery.seed, 29]), np.random.default_rng([self.scenery.seed, 41])

    def project(self, point_world) -> np.ndarray:
        """Exact (u, v) pixel position of world point(s) in the camera frame (see camera.py)."""
        return self.camera.project(point_world)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
