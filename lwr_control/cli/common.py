"""What the commands share: option types, the JSON printer, the progress bar, the trash options."""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import shlex
import signal
import sys
from pathlib import Path

from perception.outputs import finite

from ..limits import MAX_EPISODE_S
from ..policies import POLICIES

EPILOG = "Run 'lwr COMMAND --help' for the options of a command."
POLICY_CHOICES = list(POLICIES)
CAMERA_POLICIES = ["cnn", "convrnn"]  # the ones a perception server can host


class DefaultsFormatter(argparse.HelpFormatter):
    """Shows an option's default after its help, unless the help already says it."""

    def _get_help_string(self, action):
        text = action.help or ""
        unset = action.default is None or action.default is False or action.default == argparse.SUPPRESS
        if not action.option_strings or unset or re.search(r"\bdefault(?![-\w])", text):   # not "default-scene"
            return text
        return text + " (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """Every command's parser: defaults shown in --help, a mistake told in one line."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)
        # the innermost parser's wins: the parsed command line's full name, e.g. "lwr dataset generate"
        self.set_defaults(command_prog=self.prog)

    def error(self, message: str):
        # argparse's own prints the whole usage block before the line that names the option
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


# Option types: argparse reports their ArgumentTypeError as "argument --OPTION: message", exit 2.
def _integer(minimum: int, maximum: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum or (maximum is not None and value > maximum):
            bound = f"in {minimum}..{maximum}" if maximum is not None else f">= {minimum}"
            raise argparse.ArgumentTypeError(f"must be an integer {bound}, got {value}")
        return value
    return parse


def _number(minimum: float | None = None, above: float | None = None, maximum: float | None = None):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum:g}, got {text}")
        if above is not None and value <= above:
            raise argparse.ArgumentTypeError(f"must be > {above:g}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum:g}, got {text}")
        return value
    return parse


positive_int, non_negative_int = _integer(1), _integer(0)
seed_int = _integer(0, 2**32 - 1)  # the range numpy's and scikit-learn's seeds share
crf_int = _integer(0, 51)  # libx264's constant rate factor
grid_sides = _integer(2, 100)   # a grid spans the region from edge to edge: two starts a side at least
# counts of a run: a million cnn episodes take weeks of this machine, 100 000 motions about half a
# terabyte; past them a typo would only fill memory with their draws before the first result
episode_count, motion_count = _integer(1, 10**6), _integer(1, 10**5)
# the teacher evaluates every component in each control tick, and EM gives each one a share of the
# demonstrations' samples: past 100 both the tick and the data per component suffer
gmm_components = _integer(1, 100)
crops_per_object = _integer(1, 10000)  # each crop is a render of its own; the default gallery has 50
view_size = _integer(8, 480)  # pixels a side of a network's view: the detector's maps need 8, the frame's square has 480
finite_float, non_negative_float, positive_float = _number(), _number(minimum=0.0), _number(above=0.0)
duration_s = _number(above=0.0, maximum=MAX_EPISODE_S)
learning_rate = _number(above=0.0, maximum=1.0)  # Adam's step: past 1 one step outgrows a weight
MAX_DISTURB_RATE = 10.0  # pushes per second: past it a person does nothing but push
disturb_rate = _number(minimum=0.0, maximum=MAX_DISTURB_RATE)


def add_config_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path,
                   help="TOML file of settings: the [episode], [gate], [ik], [filter], [scene] and [sort] tables "
                        "(lwr_control/config.py; a table left out keeps the shipped settings); default: the shipped "
                        "settings")


def sweep_config(path: Path | None, duration: float | None = None, video: bool = True):
    """The settings of the --config file `path` (or the shipped ones), with the command line's duration
    and video; every field checked where SweepConfig is."""
    from dataclasses import replace

    from ..config import SweepConfig

    overrides = {} if duration is None else {"duration": duration}
    config = SweepConfig.from_toml(path, **overrides) if path else SweepConfig(**overrides)
    return config if video else replace(config, video=False)


def check_teacher(teacher, policy: str, config) -> None:
    """A --teacher given is read before any work, whatever the policy: it is also the reference that
    every policy's forcing is compared with (an episode's forcing_error); the teacher policy's, given
    or shipped, must have been taught in the scene of `config` (episode/teacher_file.py)."""
    from ..episode import DEFAULT_TEACHER
    from ..episode.teacher_file import load_teacher

    if teacher is not None:
        load_teacher(teacher)
    if policy == "teacher":
        load_teacher(teacher or DEFAULT_TEACHER, config)


def check_weights(policy: str, weights, networks=("cnn", "convrnn")) -> None:
    """--weights only with a policy of a network (`networks`): another policy would ignore it unread."""
    if weights is not None and policy not in networks:
        raise ValueError(f"--weights names the network of --policy {' or '.join(networks)}; --policy {policy} "
                         "takes none")


def parsed_by(parse):
    """An option type from a parser that raises ValueError (its message becomes argparse's)."""
    def option(text: str):
        try:
            return parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return option


def output_path(text: str) -> Path:
    """An output's path: an empty one would be the current folder, whatever it holds."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path; give the name of the output")
    return Path(text)


def object_name(text: str) -> str:
    """A trash object's name (world/trash.py), so a mistake is told with the option that gave it."""
    from ..world.trash import OBJECTS

    if text not in OBJECTS:
        raise argparse.ArgumentTypeError(f"unknown object {text!r}; known objects: {', '.join(OBJECTS)}")
    return text


def object_names(text: str) -> list[str]:
    """Comma-separated trash objects' names, at least one."""
    names = [name.strip() for name in text.split(",")]
    if not any(names):
        raise argparse.ArgumentTypeError(f"no object name in {text!r}")
    if not all(names):   # "a,,b" or a trailing comma: a name left out by mistake, not to be guessed
        raise argparse.ArgumentTypeError(f"an empty name in {text!r}")
    return [object_name(name) for name in names]


def torch_device(text: str) -> str:
    """A torch device this machine has: cpu, or cuda[:N] where CUDA is available."""
    import torch

    try:
        device = torch.device(text)
    except (RuntimeError, TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a device (cpu, cuda or cuda:N)") from None
    if device.type not in ("cpu", "cuda"):
        raise argparse.ArgumentTypeError(f"{text!r}: training runs on cpu or cuda")
    if device.type == "cuda" and not torch.cuda.is_available():
        raise argparse.ArgumentTypeError(f"{text!r}: CUDA is not available on this machine")
    if device.type == "cuda" and (device.index or 0) >= torch.cuda.device_count():
        raise argparse.ArgumentTypeError(f"{text!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return text


@contextlib.contextmanager
def signals_call(handler):
    """SIGINT and SIGTERM call handler(signum, frame) while the block runs; the old handlers after."""
    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, previous in old.items():
            signal.signal(sig, previous)


@contextlib.contextmanager
def stoppable(stack):
    """While the block runs, Ctrl-C, SIGTERM and the stop button (safety.StopServer) stop the stack's
    episode under control: the arm brakes, the log is completed, then the run ends."""
    from safety import StopServer

    def on_signal(signum, frame):
        stack.stop(f"signal {signal.Signals(signum).name}")

    with signals_call(on_signal), StopServer(on_stop=stack.stop):
        yield


def run_folder(out: Path | None, prefix: str = "") -> Path:
    """--out, or a new folder runs/<prefix><date>-<time>."""
    from datetime import datetime

    return out or Path("runs") / datetime.now().strftime(f"{prefix}%Y%m%d-%H%M%S")


def stop_note(summary: dict) -> str:
    """The end of a run's line: its controlled stop, if there was one."""
    return f"; controlled stop: {summary['stop_reason']}" if summary["stop_reason"] else ""


def check_resume(args) -> None:
    if args.resume and args.out is None:
        raise ValueError("--resume needs --out DIR, the folder of the evaluation to continue")


def command_line() -> str:
    """The command as it was typed, for results to name what made them (docs/results/)."""
    return shlex.join(["lwr", *sys.argv[1:]])


def print_json(obj, **kwargs) -> None:
    """Print obj as JSON that any parser reads: NaN and infinities become null (JSON has neither)."""
    print(json.dumps(finite(obj), allow_nan=False, **kwargs))


def add_trash_options(p: argparse.ArgumentParser, per_object: bool = False) -> None:
    """--trash-xy or --trash-rel; `per_object`: repeatable, one per object of --task sort, in order."""
    g = p.add_mutually_exclusive_group()
    each = dict(action="append") if per_object else {}
    again = "; --task sort: one per object, in --objects' order" if per_object else ""
    g.add_argument("--trash-xy", nargs=2, type=finite_float, metavar=("X", "Y"), **each,
                   help="start position of the trash on the table, metres in the robot's base frame" + again)
    g.add_argument("--trash-rel", nargs=2, type=finite_float, metavar=("A", "B"), **each,
                   help="start position relative to the start region: (0,0) and (1,1) are its corners, "
                        "values outside [0, 1] lie outside it" + (again + " (relative to the [sort] region)"
                                                                  if per_object else "")
                        + "; with neither, the start is drawn inside the region from --seed")


def check_trash_start(args, layout, start, object_name: str) -> None:
    """A start given by --trash-xy or --trash-rel where the object can stand, or one line naming the option."""
    from ..world.trash import trash_spec

    given = "--trash-xy" if args.trash_xy else "--trash-rel" if args.trash_rel else None
    problem = given and layout.start_problem(*start, margin=trash_spec(object_name).footprint_radius())
    if problem:
        raise ValueError(f"{given}: {object_name} at ({start[0]:.3f}, {start[1]:.3f}) m {problem}")


def add_push_style_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--push-style", default="teleport", choices=["teleport", "hand"],
                   help="how a push moves the trash: teleport = it is put at its new place between two ticks, "
                        "unseen; hand = a person's hand and forearm come into view, push it through contact "
                        "(DX, DY: the stroke) and leave; a push whose hand would come near the arm is skipped "
                        "and counted (pushes_skipped)")


def _scene_seed(allow_random: bool):
    def parse(text: str):
        if text == "random":
            if not allow_random:
                raise argparse.ArgumentTypeError("'random' is for lwr eval, lwr dataset generate and "
                                                 "lwr sort-detector data; give an integer")
            return None
        return seed_int(text)
    return parse


def _distractors(allow_random: bool):
    integer = _integer(-2**31)

    def parse(text: str):
        if text == "random" and allow_random:
            return None
        return integer(text)
    return parse


def add_scene_options(p: argparse.ArgumentParser, allow_random: bool) -> None:
    """The scene's look (lwr_control/world/scenery.py); `allow_random`: --scene-seed random draws a
    new scene per episode or motion from the run's --seed."""
    g = p.add_argument_group("scene")
    g.add_argument("--scene-seed", type=_scene_seed(allow_random), default=0, metavar="K",
                   help="draw the table texture, lights, camera offset and image effects from seed K; 0: the "
                        "calibrated scene" + ("; 'random': a new scene per episode or motion, from --seed" if allow_random else ""))
    g.add_argument("--table-texture", type=Path, metavar="PATH",
                   help="an RGB image (PNG or JPEG, e.g. a photograph of a desk) stretched over the table top")
    g.add_argument("--camera-offset", nargs=6, type=finite_float, metavar=("DX", "DY", "DZ", "DROLL", "DPITCH", "DYAW"),
                   help="camera offset from the calibrated pose in its own frame (x image right, y image down, "
                        "z along the optical axis; m, deg; roll, then pitch, then yaw; default: the scene's, none for K = 0)")
    g.add_argument("--distractors", type=_distractors(allow_random), default=0, metavar="N",  # 0..4: SceneOptions' check
                   help="objects that are not trash (cup, pen, tape, phone) on the table off the sweep's path, 0-4"
                        + ("; 'random': 0-4 drawn with each scene" if allow_random else ""))


def scene_options(args):
    """The checked scene options of a command's arguments (world.scenery.SceneOptions)."""
    from ..world.scenery import SceneOptions

    return SceneOptions(args.scene_seed, args.table_texture, args.camera_offset, args.distractors)


def scenery_from_args(args, layout):
    """The one scenery of a command that takes no 'random' scene options (add_scene_options' allow_random
    False): neither the run's seed nor the episode draws it."""
    return scene_options(args).scenery(layout)


def progress_bar(total: int, desc: str, unit: str, quiet: bool, every: int = 1):
    from tqdm import tqdm

    # on a terminal the bar is wiped when done; in a log (no terminal to wipe it) its last state ends
    # its line, so an error printed after it starts a line of its own
    bar = tqdm(total=total, unit=unit, desc=desc, disable=quiet, leave=not sys.stderr.isatty(), mininterval=0.5,
               file=sys.stderr)

    def progress(k, n):
        if k % every == 0 or k == n:
            bar.update(k - bar.n)

    return bar, progress


@contextlib.contextmanager
def lazy_progress(desc: str, unit: str, quiet: bool):
    """A progress(k, n) whose bar is made on its first call (after the input was checked, so an
    error stays one line), closed when the block ends."""
    bars = []

    def progress(k, n):
        if not bars:
            bars.append(progress_bar(n, desc, unit, quiet))
        bars[0][1](k, n)

    try:
        yield progress
    finally:
        for bar, _ in bars:
            bar.close()
