"""`SweepEnv` (`LwrSweep-v0`): the sweeping episode as a Gymnasium environment, one step a camera period.

One `step` is the control ticks from one camera frame to the next (1/30 s: 16 or 17 ticks at 500
Hz). The action (spaces.py, actions.py) gives the DMP its forcing terms for those ticks; the DMP,
the IK, the safety gate and the physics run inside, as the Episode (lwr_control.episode) runs them
for `lwr run` and `lwr eval`. The observation is taken at the next camera tick, after its frame,
before its control: what a camera-driven policy has when it chooses the forcing.

Episodes are drawn as `lwr eval` draws them (tools/evaluation.draw_episodes): `reset(seed=S)`
starts episode 0 of `lwr eval --seed S`, each further `reset()` the next one, and
`reset(seed=S, options={"episode": i})` episode i (its trash start, object, pushes and scene, for
the env's objects, region, disturb_rate, push_style and scene, which take eval's defaults).
Without any seed, the first reset draws the run's seed from `self.np_random`.

Reward: reward.py. `terminated`: the trash is in the dustpan (unless end_on_success=False) or the
arm stood still after a safety stop (`info["stop_reason"]`), never while a stop still brakes;
`truncated`: the time limit (config.duration; a stop braking then runs on to standstill). `info`: stop_reason, violations (how many of the audit's five requirements the
commands sent so far fail, safety.audit), trash_xy (the true position), success, frame_time (when
the observation's image was taken: it lags a frame, episode/frame_pipeline.py), episode and object.

Not reproduced from `lwr eval`'s camera-driven runs, as the env has no perception of its own: the
activation check (episode/activation.py; an agent runs it, cnn_agent.py) and the watchdog's ageing
of frames the perception does not answer.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np

from safety import audit_commands

from ..config import SweepConfig
from ..episode import Episode, Hook, Stack, SweepTask
from ..episode.stack import PUSH_STYLES
from ..episode.task import REGIONS
from ..tools.evaluation import check_disturb_rate, episode_spec, episode_starts
from ..world.camera import network_crop
from ..world.scenery import SceneOptions
from ..world.trash import trash_spec
from . import reward as rewards
from .actions import HeldForcing, to_forcing
from .spaces import IMAGE_SIZE, action_space, observation_space, observe, view_of


class _LatestFrame(Hook):
    """Keeps the newest camera frame the episode took: the network's square rendered on its own at
    the observed image's size (world/camera.network_crop), as the cnn policy sees it, and for
    render_mode "rgb_array" the whole frame too."""

    frame = None

    def __init__(self, image_size: int, whole_frame: bool):
        self.wants_crop, self.wants_frames = network_crop(image_size), whole_frame

    def initialize_episode(self, episode: Episode) -> None:
        self.frame = None

    def after_frame(self, episode: Episode, frame, percept) -> None:
        self.frame = frame


class SweepEnv(gym.Env):
    """The sweep, one camera period a step (see the module's docstring); arguments as `lwr eval`'s
    options where they share a name, `action` "forcing" or "tool" (spaces.py), `image_size` the
    side of the observed image, `config` the episode's settings (duration: the time limit)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, action: str = "forcing", image_size: int = IMAGE_SIZE, objects=("marker",),
                 region: str = "inside", disturb_rate: float = 0.0, push_style: str = "teleport",
                 scene: SceneOptions = SceneOptions(), config: SweepConfig = SweepConfig(video=False),
                 end_on_success: bool = True, render_mode: str | None = None):
        _check_arguments(image_size, objects, region, push_style, render_mode)
        self.action_space = action_space(action, config.scene)
        self.stack = Stack(config)
        self.config, self.layout = config, config.scene
        self.action, self.image_size, self.objects, self.region = action, int(image_size), list(objects), region
        self.disturb_rate, self.push_style, self.scene = disturb_rate, push_style, scene
        self.end_on_success, self.render_mode = end_on_success, render_mode
        self.observation_space = observation_space(self.image_size)
        self.metadata = {**self.metadata, "render_fps": config.camera_fps}
        self._policy, self._frames = HeldForcing(), _LatestFrame(self.image_size, render_mode == "rgb_array")
        check_disturb_rate(disturb_rate)
        self._run_seed, self._next, self.episode = None, 0, None
        self._starts, self._walked = None, 0   # the run's start stream (episode_starts), episodes taken from it

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        index = options.pop("episode", None)
        if options:
            raise ValueError(f"reset: unknown option(s) {sorted(options)}; known: episode")
        if seed is not None:
            self._run_seed, self._next, self._starts = int(seed), 0, None
        elif self._run_seed is None:
            self._run_seed = int(self.np_random.integers(2**31))
        index = self._next if index is None else index
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
            raise ValueError(f"reset: option 'episode' must be an integer >= 0, got {index!r}")
        self._next = int(index) + 1
        self._drawn = spec = self._spec(int(index))
        world = self.stack.world(spec.object_name, spec.scenery)
        hooks = [PUSH_STYLES[self.push_style](spec.disturbances, self.config.control_dt), self._frames]
        self.episode = Episode(world, self.stack.ik, self.stack.gate(), self._policy, self.config, self.stack.q_home,
                               SweepTask(self.layout, spec.trash_xy), hooks)
        self.episode.reset()
        self._sensed = self.episode.sense()
        self._distance = self.layout.dustpan_distance(world.trash_position())
        self._over = False
        return self._observation(), self._info()

    def _spec(self, index: int):
        """Episode `index` of the run, as draw_episodes gives it; the start stream is walked on from the
        last episode taken (from its beginning only to go back), so a reset costs the same at any index."""
        if self._starts is None or index < self._walked:
            self._starts, self._walked = episode_starts(self._run_seed, self.objects, self.region), 0
        for _ in range(index - self._walked):
            next(self._starts)
        ab, name = next(self._starts)
        self._walked = index + 1
        return episode_spec(index, ab, name, self._run_seed, self.layout, self.disturb_rate, self.scene)

    def step(self, action):
        if self.episode is None or self._over:
            raise RuntimeError("step: the episode is over (or was never started); call reset()")
        episode = self.episode
        self._policy.F = to_forcing(action, self.action, self.action_space, episode.dmp)
        episode.act(self._sensed)
        while not episode.done:
            self._sensed = episode.sense()
            if self._sensed.camera:
                break
            episode.act(self._sensed)
        success = bool(episode.world.trash_in_dustpan())
        # a stop still braking runs on (episode.done): no episode ends with the arm moving
        terminated = ((episode.task.should_terminate(episode) or (self.end_on_success and success))
                      and not episode.gate.stopping)
        truncated = not terminated and episode.done   # the time limit, and any stop braked to standstill
        self._over = terminated or truncated
        if self._over:
            episode.finish()
        distance = self.layout.dustpan_distance(episode.world.trash_position())
        reward = rewards.reward(self._distance, distance, self._over and success)
        self._distance = distance
        return self._observation(), reward, terminated, truncated, self._info()

    def render(self):
        """The latest camera frame at full size (480x640x3 RGB), for render_mode "rgb_array"."""
        if self.render_mode == "rgb_array" and self._frames.frame is not None:
            return self._frames.frame.image.copy()
        return None

    def close(self):
        self.stack.close()

    def _observation(self) -> dict:
        view = view_of(self._frames.frame.crop, self.image_size, self.episode.world)
        return observe(self.episode, view)

    def _info(self) -> dict:
        episode, stop = self.episode, self.episode.gate.last_stop
        commands = np.vstack([episode.q_home, *episode.commands])  # rested at q_home, as the summary audits
        return {"stop_reason": None if stop is None else stop.reason,
                "violations": audit_commands(commands, self.config.control_dt, episode.gate.limits).violations,
                "trash_xy": episode.world.trash_position()[:2].copy(),
                "success": bool(episode.world.trash_in_dustpan()), "frame_time": self._frames.frame.t,
                "episode": self._drawn.index, "object": self._drawn.object_name}


def _check_arguments(image_size, objects, region, push_style, render_mode) -> None:
    """One line naming the argument for a value the env cannot take (action: spaces.action_space)."""
    if isinstance(image_size, bool) or not isinstance(image_size, (int, np.integer)) or not 8 <= image_size <= 480:
        raise ValueError(f"image_size must be an integer in 8..480 (pixels), got {image_size!r}")
    if isinstance(objects, str) or not objects:
        raise ValueError(f"objects must be a non-empty list of object names, got {objects!r}")
    for name in objects:
        trash_spec(name)
    if region not in REGIONS:
        raise ValueError(f"region must be one of {', '.join(REGIONS)}, got {region!r}")
    if push_style not in PUSH_STYLES:
        raise ValueError(f"push_style must be one of {', '.join(PUSH_STYLES)}, got {push_style!r}")
    if render_mode not in (None, *SweepEnv.metadata["render_modes"]):
        raise ValueError(f"render_mode must be None or one of {SweepEnv.metadata['render_modes']}, got {render_mode!r}")
