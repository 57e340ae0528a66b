"""The sort task's world: the sweeping world with several trash objects and one dustpan per class.

It is a SweepWorld whose trash is one of its objects at a time, the one `select`ed (the object
being swept): the stepper, the camera and the hooks see that object's position as the trash's,
as they do in the one-object world. The first object is the SweepWorld's own trash, the others
and the pans are attached before the model is compiled (`_attach_fixtures`); the one-object world
is built as before, so the sweeping task is unchanged.

The physics judges each object: in a pan (its class's or another's), on the table or off it.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from .dustpan import Dustpan
from .layout import Layout
from .sim import SweepWorld
from .trash import Trash, trash_spec

OFF_TABLE = "off_table"
ON_TABLE = "on_table"
FALLEN_Z = -0.02  # m: a centre this far below the table top has fallen off it


class SortWorld(SweepWorld):
    def __init__(self, object_names, pans: dict[str, Layout], layout: Layout = Layout(), **kwargs):
        """`object_names`: the objects, each at most once; `pans`: class name -> the layout whose
        dustpan is that class's collection point (sort/config.py pan_layout). Keyword arguments as
        SweepWorld's (camera, timestep, control_dt, scenery, ...)."""
        names = tuple(object_names)
        if not names or len(set(names)) != len(names):
            raise ValueError(f"the sort world takes each object at most once, got {', '.join(names) or 'none'}")
        self.object_names, self.pans = names, dict(pans)
        self._others = [Trash(trash_spec(name)) for name in names[1:]]
        super().__init__(names[0], layout=layout, **kwargs)
        bind = self.physics.bind
        self._slots = [(self._trash_qpos, self._trash_dof, self._trash_body, self.spec)]
        for i, trash in enumerate(self._others, 1):
            joint = bind(self._joints[i - 1])
            self._slots.append((int(joint.qposadr), int(joint.dofadr), int(bind(trash.body).element_id), trash.spec))
        self.target = 0

    def _attach_fixtures(self, root) -> None:
        """A pan per class and every object but the first (the SweepWorld attaches that one)."""
        for name, pan in self.pans.items():
            root.attach(Dustpan(pan, name=f"dustpan_{name}").mjcf_model)
        self._joints = []
        for i, trash in enumerate(self._others, 1):
            self._joints.append(root.attach(trash.mjcf_model).add("freejoint", name=f"trash{i}"))

    # --- which object is the trash -----------------------------------------------------------
    def select(self, index: int) -> None:
        """Make object `index` the world's trash (trash_position, place_trash, move_trash)."""
        self._trash_qpos, self._trash_dof, self._trash_body, self.spec = self._slots[index]
        self.target = index

    @contextmanager
    def selected(self, index: int):
        """Object `index` is the trash inside the block, the one selected before it after."""
        before = self.target
        self.select(index)
        try:
            yield
        finally:
            self.select(before)

    # --- episode -----------------------------------------------------------------------------
    def reset_objects(self, q0, starts) -> None:
        """Arm at rest at q0, object i at rest at starts[i], time 0; the first object selected."""
        starts = np.asarray(starts, dtype=float)
        if starts.shape != (len(self._slots), 2):
            raise ValueError(f"give {len(self._slots)} starts (x, y), got shape {starts.shape}")
        self.select(0)
        self.reset(q0, starts[0])
        for i in range(1, len(self._slots)):
            with self.selected(i):
                self.place_trash(starts[i])

    def turn_over(self, index: int) -> None:
        """Object `index` upside down where it lies, at rest (as a knock of the blade turns a sponge)."""
        with self.selected(index):
            self.place_trash(self.trash_position()[:2], upside_down=True)

    def move_object(self, index: int, dx: float, dy: float) -> None:
        """Displace object `index` by (dx, dy), as a person's hand would."""
        with self.selected(index):
            self.move_trash(dx, dy)

    # --- state -------------------------------------------------------------------------------
    def object_positions(self) -> np.ndarray:
        """(n, 3) centres of the objects, in their order."""
        return np.array([self._data.xpos[body] for _, _, body, _ in self._slots])

    def object_place(self, index: int) -> str:
        """Where object `index` is, as the physics has it: the class name of the pan its centre lies
        in, ON_TABLE, or OFF_TABLE (its centre beyond the table's edge or fallen below its top)."""
        x, y, z = self._data.xpos[self._slots[index][2]]
        for name, pan in self.pans.items():
            if pan.in_dustpan(x, y):
                return name
        return ON_TABLE if self.layout.on_table(x, y) and z > FALLEN_Z else OFF_TABLE
