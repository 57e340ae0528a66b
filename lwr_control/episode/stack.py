"""The robot-side pieces of an episode, built once and reused: what `lwr run` and `lwr eval` drive."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from dmp import TaskParameterizedGMR
from perception.shipped import MARKER, SHIPPED_CONVRNN, shipped_weights
from safety import SafetyGate, WorkspaceBox, WorkspaceCheck, lwr4plus_limits

from ..config import SweepConfig
from ..ik import IK
from ..policies import POLICIES, DemoForcing, Policy, TeacherForcing, ZeroForcing
from ..policies.demonstrator import sweep_demonstration
from ..robot import LWR_URDF
from ..world import SweepWorld
from ..world.scenery import Scenery
from .activation import Activation
from .hand_pushes import HandPushes
from .hooks import EXTRA_COLUMNS, Faults, PerceptionScore, Pushes, Recording, TeacherComparison, TickObserver, Timer
from .plots import plot_forcing
from .recorder import EpisodeRecorder
from .stepper import Episode, make_dmp
from .task import SweepTask, home_configuration
from .teacher_file import load_teacher, scene_mismatch

DATA_DIR = Path(__file__).resolve().parents[1] / "data"
DEFAULT_TEACHER = DATA_DIR / "teacher.npz"
DEFAULT_WEIGHTS = shipped_weights("marker")
DEFAULT_CONVRNN_WEIGHTS = SHIPPED_CONVRNN
PUSH_STYLES = {"teleport": Pushes, "hand": HandPushes}  # how a push of the trash is made (--push-style)


def default_weights(policy: str, object_name: str = MARKER) -> Path | None:
    """The shipped weights of a camera-driven policy for a trash object (None for the other policies).

    cnn: the marker model for the marker, the real-objects model for the others (the thesis' two
    models); convrnn: its marker model for every object (the thesis trained no other).
    """
    if policy == "cnn":
        return shipped_weights(object_name)
    return {"convrnn": DEFAULT_CONVRNN_WEIGHTS}.get(policy)


def arm_ik(config: SweepConfig) -> IK:
    """The LWR's IK at the blade's tool frame, with the config's [ik] settings, as every stack has it."""
    return IK.from_urdf(LWR_URDF, "tool", config.ik)


def require_policy_files(policy: str, teacher_path, weights_path, config: SweepConfig) -> None:
    """Fail early, with the command that makes it, when a policy's file is missing; a teacher file
    that holds no teacher, or one taught in another scene than `config`'s, is named too (it is read
    here, before any output is written)."""
    if policy == "teacher":
        load_teacher(teacher_path, config)
    if policy in ("cnn", "convrnn") and not Path(weights_path).is_file():
        model = " --model convrnn" if policy == "convrnn" else ""
        raise ValueError(f"weights file not found: {weights_path} (train one with 'lwr train{model}')")


def run_episode(world: SweepWorld, ik: IK, gate: SafetyGate, policy: Policy, config: SweepConfig, q_home: np.ndarray,
                trash_xy, *, recorder=None, progress=None, on_tick=None, disturbances=(), faults=(),
                realtime: bool = False, timing: dict | None = None, reference: Policy | None = None,
                push_style: str = "teleport", hooks=()) -> dict:
    """One sweep from the home configuration with the usual hooks; returns its summary. A camera-driven
    policy's motion starts only once its perception holds the trash (activation.py).

    `recorder` (frame, row) gets every frame and a log row per tick; `on_tick(obs, F)` sees what
    the policy saw and said; `timing`, a dict, receives the per-tick and per-frame durations (ns);
    `reference` (the teacher) is compared with the policy at each camera tick; `push_style` (a key of
    PUSH_STYLES) says how the disturbances move the trash; `hooks` (stepper.Hook) attach after all
    these (a Rerun recording: rerun_log.py).
    """
    dt = config.control_dt
    if push_style not in PUSH_STYLES:
        raise ValueError(f"--push-style must be one of {', '.join(PUSH_STYLES)}, got {push_style!r}")
    usual = [Activation(), Faults(faults, dt), PUSH_STYLES[push_style](disturbances, dt), PerceptionScore()]
    if reference is not None:
        usual.append(TeacherComparison(reference))
    if recorder is not None:
        usual.append(Recording(recorder))
    if on_tick is not None:
        usual.append(TickObserver(on_tick))
    if timing is not None:
        usual.append(Timer(timing))
    episode = Episode(world, ik, gate, policy, config, q_home, SweepTask(world.layout, trash_xy), [*usual, *hooks],
                      realtime)
    return episode.run(progress)


class Stack:
    """IK, home pose, a world per object and the teacher, for any number of episodes."""

    def __init__(self, config: SweepConfig = SweepConfig(), teacher_path: str | Path = DEFAULT_TEACHER, weights_path: str | Path | None = None,
                 remote: str | None = None):
        """`remote`: the endpoint of a perception server (`lwr perception-server`) that hosts the
        camera-driven policy; None runs it in this process. `weights_path` None: each camera-driven
        policy's shipped weights (default_weights)."""
        self.config, self.layout = config, config.scene
        self.remote = remote
        self.ik = arm_ik(config)
        self.q_home = home_configuration(self.ik, self.layout)
        self.ik.posture = self.q_home
        self.teacher_path = Path(teacher_path)
        self.weights_path = None if weights_path is None else Path(weights_path)
        self._teacher = None
        self._worlds: dict[str, SweepWorld] = {}
        self.scenery = Scenery()
        self._gate: SafetyGate | None = None
        self._pending_stop: str | None = None

    def world(self, object_name: str, scenery: Scenery | None = None) -> SweepWorld:
        """The world of an object in `scenery` (None: the last one asked for, at first Scenery()).
        Another scenery than the last closes every world first (renderers and GL contexts with them)."""
        if scenery is not None and scenery != self.scenery:
            self.close()
            self.scenery = scenery
        if object_name not in self._worlds:
            self._worlds[object_name] = SweepWorld(object_name, layout=self.layout, timestep=self.config.physics_dt,
                                                   control_dt=self.config.control_dt, scenery=self.scenery)
        return self._worlds[object_name]

    def teacher(self) -> TaskParameterizedGMR:
        """The teacher file's, refused (ValueError) if it was taught in another scene (teacher_file.py)."""
        problem = scene_mismatch(self._read_teacher(), self.config, self.teacher_path)
        if problem:
            raise ValueError(problem)
        return self._teacher

    def _read_teacher(self) -> TaskParameterizedGMR:
        if self._teacher is None:
            self._teacher = load_teacher(self.teacher_path)
        return self._teacher

    def weights_for(self, policy: str, object_name: str = MARKER) -> Path:
        """The weights a camera-driven policy loads: the ones given, else its shipped ones for the object."""
        return self.weights_path or default_weights(policy, object_name)

    def reference(self) -> TeacherForcing | None:
        """The teacher at the true state, to compare a policy's forcing with; None without a teacher
        file, or with one taught in another scene, whose forcing is no reference for this one."""
        if not self.teacher_path.is_file() or scene_mismatch(self._read_teacher(), self.config, self.teacher_path):
            return None
        return TeacherForcing(self._teacher)

    def policy(self, name: str, trash_start, object_name: str = MARKER):
        if self.remote is not None:  # the policy runs in the perception server; this checks it answers
            from ..policies.remote import RemoteForcing, hosted_settings

            return RemoteForcing(self.remote, name, max_hold=self.config.perception_timeout,
                                 settings=hosted_settings(self.config))
        if name == "straight":
            return ZeroForcing()
        if name == "demo":  # the scripted demonstration for this start, through the DMP (an oracle)
            t, X = sweep_demonstration(self.layout, trash_start, self.config.duration, self.config.control_dt)
            return DemoForcing(make_dmp(self.config), t, X)
        if name == "teacher":
            return TeacherForcing(self.teacher())
        if name == "cnn":  # guided by the camera alone; torch is imported only for it
            from ..policies.cnn import CNNForcing

            return CNNForcing(self.weights_for("cnn", object_name), self.config.filter, self.config.crop_render)
        if name == "convrnn":  # the thesis' first network (Fig. 2.6), camera alone
            from ..policies.convrnn import ConvRNNForcing

            return ConvRNNForcing(self.weights_for("convrnn"))
        raise ValueError(f"unknown policy {name!r}; known: {', '.join(POLICIES)}")

    def gate(self) -> SafetyGate:
        return self.gate_at(self.q_home)

    def gate_at(self, q0) -> SafetyGate:
        """A fresh gate with the arm at rest at q0: watchdog on perception, workspace box above the
        table, following-error supervision; settings from config.gate."""
        lo, hi = self.layout.table_min, self.layout.table_max
        c, dt = self.config.gate, self.config.control_dt
        box = WorkspaceBox.above_table((lo[0], hi[0]), (lo[1], hi[1]), table_z=0.0, height=c.workspace_height,
                                        contact_allowance=c.contact_allowance)
        return SafetyGate(lwr4plus_limits(), dt, np.asarray(q0, dtype=float), margin=c.margin,
                          max_target_step=c.max_target_step, max_age={"perception": self.config.perception_timeout},
                          max_hold=c.max_hold,
                          workspace=WorkspaceCheck(self.ik.position, box), following_error=c.following_error,
                          following_ticks=max(1, round(c.following_time / dt)))

    def arm_gate(self, q0=None) -> SafetyGate:
        """A fresh gate with the arm at rest at q0 (None: at home) for the next episode, which the stop
        button reaches from now on (a press before it stops it at once); the caller calls disarm_gate
        after the episode."""
        self._gate = gate = self.gate() if q0 is None else self.gate_at(q0)
        if self._pending_stop is not None:
            gate.stop(self._pending_stop)
            self._pending_stop = None
        return gate

    def disarm_gate(self) -> None:
        """After an episode: a press reaches the next one."""
        self._gate = None

    def stop(self, reason: str) -> None:
        """The stop button (any thread, a signal handler too): the running episode stops; pressed
        before one runs, the next one stops at its first tick."""
        gate = self._gate
        if gate is not None:
            gate.stop(reason)
        else:
            self._pending_stop = self._pending_stop or reason

    def run(self, policy: str, object_name: str, trash_start, out_dir: str | Path | None = None,
            progress=None, on_tick=None, meta: dict | None = None, disturbances=(), faults=(),
            realtime: bool = False, recorder=None, timing: dict | None = None, scenery: Scenery | None = None,
            push_style: str = "teleport", hooks=()) -> dict:
        """One episode in `scenery` (None: the stack's last, see `world`); with `out_dir`, also its
        video, log and summary files (`meta` joins the summary, and the scenery's as_dict "scenery");
        `push_style`: how the disturbances are made (PUSH_STYLES); `hooks` join the usual ones (run_episode).

        A `recorder` of the caller's (frame(image), row(values)) is used instead, and not closed here.
        """
        world = self.world(object_name, scenery)
        start = np.asarray(trash_start, dtype=float)
        world.place_trash(start)  # validates the start before any output is written
        own = recorder is None and out_dir is not None
        timing = {} if timing is None else timing
        pol = None
        try:
            self.arm_gate()
            pol = self.policy(policy, start, object_name)
            if own:
                recorder = EpisodeRecorder(out_dir, EXTRA_COLUMNS, fps=self.config.camera_fps,
                                           video=self.config.video)
            summary = run_episode(world, self.ik, self._gate, pol, self.config, self.q_home, start,
                                  recorder=recorder, progress=progress, on_tick=on_tick,
                                  disturbances=tuple(disturbances), faults=tuple(faults), realtime=realtime,
                                  timing=timing, reference=self.reference(), push_style=push_style, hooks=hooks)
        except BaseException:
            if own and recorder is not None:
                recorder.abort()
            raise
        finally:
            self.disarm_gate()
            if pol is not None:
                pol.close()
        summary["scenery"] = world.scenery.as_dict()
        summary.update(meta or {})
        if own:
            recorder.close(summary)
            plot_forcing(Path(out_dir) / "log.csv", Path(out_dir) / "forcing.png", pol.name, summary["disturbances"])
        return summary

    def close(self) -> None:
        for world in self._worlds.values():
            world.close()
        self._worlds.clear()
