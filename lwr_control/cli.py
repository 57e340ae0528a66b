"""`lwr`: the command-line launcher of the sweeping stack."""
from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from dataclasses import replace
from datetime import datetime
from pathlib import Path

import numpy as np

from .episode.events import Disturbance, Fault

EPILOG = "Run 'lwr COMMAND --help' for the options of a command."
POLICY_CHOICES = ["cnn", "convrnn", "teacher", "demo", "straight"]
MAX_DURATION_S = 3600.0  # an hour of simulated time: far past any sweep, and it still ends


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
finite_float, non_negative_float, positive_float = _number(), _number(minimum=0.0), _number(above=0.0)
duration_s = _number(above=0.0, maximum=MAX_DURATION_S)


def _parsed_by(parse):
    """An option type from a parser that raises ValueError (its message becomes argparse's)."""
    def option(text: str):
        try:
            return parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return option


def object_names(text: str) -> list[str]:
    """Comma-separated names, at least one."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"no object name in {text!r}")
    return names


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


def print_json(obj, **kwargs) -> None:
    """Print obj as JSON that any parser reads: NaN and infinities become null (JSON has neither)."""
    print(json.dumps(_finite(obj), allow_nan=False, **kwargs))


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _add_trash_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--trash-xy", nargs=2, type=finite_float, metavar=("X", "Y"),
                   help="start position of the trash on the table, metres in the robot's base frame")
    g.add_argument("--trash-rel", nargs=2, type=finite_float, metavar=("A", "B"),
                   help="start position relative to the start region: (0,0) and (1,1) are its corners, "
                        "values outside [0, 1] lie outside it")


def build_parser() -> argparse.ArgumentParser:
    from .policies.remote import DEFAULT_ENDPOINT

    parser = argparse.ArgumentParser(
        prog="lwr", epilog=EPILOG,
        description="Vision-guided DMP sweeping with a simulated KUKA LWR 4+: run episodes, solve IK, benchmark.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run one simulated sweeping episode (video, log, summary)",
                         description="Run one episode in the simulator and write episode.mp4, log.csv and "
                                     "summary.json into --out.")
    run.add_argument("--policy", default="cnn", choices=POLICY_CHOICES,
                     help="what shapes the motion: cnn = the thesis' CNN on the camera image (default); "
                          "convrnn = the thesis' first network (CONVRNN, Fig. 2.6) on the camera image; "
                          "teacher = the GMR teacher fed with the true trash position; demo = the scripted "
                          "demonstration for the true start; straight = zero forcing (the straight line H -> G)")
    run.add_argument("--weights", type=Path, help="cnn or convrnn weights (default: the policy's model shipped "
                                                  "for --object: cnn marker or real-objects, convrnn marker)")
    run.add_argument("--teacher", type=Path, help="teacher file (default: the one shipped in the package)")
    run.add_argument("--object", default="marker", help="trash object: marker, sponge, paper_ball, bottle_cap, cardboard")
    _add_trash_options(run)
    run.add_argument("--seed", type=seed_int, default=0, help="seed of every random choice (default 0)")
    run.add_argument("--out", type=Path, help="output folder (default runs/<timestamp>/)")
    run.add_argument("--overwrite", action="store_true", help="replace an earlier run's files in --out")
    run.add_argument("--config", type=Path, help="TOML file with an [episode] table (see lwr_control/config.py)")
    run.add_argument("--duration", type=duration_s, help="simulated seconds (default 10)")
    run.add_argument("--disturb", action="append", default=[], metavar="T:DX:DY",
                     type=_parsed_by(Disturbance.parse),
                     help="move the trash by DX, DY metres at T seconds, like a person's hand (repeatable)")
    run.add_argument("--fault", action="append", default=[], metavar="KIND@T", type=_parsed_by(Fault.parse),
                     help="inject a fault at T seconds: camera-freeze, perception-nan, perception-crash, "
                          "target-jump, stop-button or arm-blocked (A1 seized: the arm cannot follow; the "
                          "following-error supervision stops it) (repeatable); each ends in a controlled stop")
    run.add_argument("--realtime", action="store_true",
                     help="pace the episode to the wall clock, so a person can press 'lwr stop' in time")
    run.add_argument("--no-video", action="store_true", help="skip episode.mp4 (faster)")
    run.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    run.add_argument("--remote-perception", nargs="?", const=DEFAULT_ENDPOINT, metavar="ENDPOINT",
                     help="run the camera-driven policy in a perception server ('lwr perception-server') "
                          f"at ENDPOINT (default {DEFAULT_ENDPOINT}; loopback tcp or ipc://PATH)")

    ps = sub.add_parser("perception-server", help="serve a camera-driven policy to 'lwr run --remote-perception'",
                        description="Host the perception (and forcing head) of a camera-driven policy in its own "
                                    "process, as in the thesis' server-client set-up: answers camera frames with "
                                    "the percept and the clock with the forcing terms over ZeroMQ on this machine. "
                                    "Serves one controller of this user: the first to present the secret it writes "
                                    "to a 0600 file (removed at exit), which 'lwr run' finds itself. "
                                    "Runs until Ctrl-C or SIGTERM.")
    ps.add_argument("--endpoint", default=DEFAULT_ENDPOINT,
                    help=f"where to listen: tcp://127.0.0.1:PORT or ipc://PATH (default {DEFAULT_ENDPOINT})")
    ps.add_argument("--policy", default="cnn", choices=POLICY_CHOICES, help="the camera-driven policy (default cnn)")
    ps.add_argument("--weights", type=Path, help="network weights (default: the model shipped for --object)")
    ps.add_argument("--object", default="marker", help="trash object whose shipped weights to use (default marker)")
    ps.add_argument("--report-every", type=int, default=300, metavar="N",
                    help="print a progress line every N frames (default 300: 10 s of 30 Hz camera)")

    stop = sub.add_parser("stop", help="press the stop button of a running 'lwr run' on this machine",
                          description="Ask a running 'lwr run' (same user, this machine, over a local socket) "
                                      "for a controlled stop. Exit 0 if a controller acknowledged, 1 if none runs.")
    stop.add_argument("--reason", default="stop button (lwr stop)", help="why; it appears in the run's log")

    ik = sub.add_parser("ik", help="solve inverse kinematics for one pose",
                        description="Solve IK for a pose given as position and roll/pitch/yaw "
                                    "(R = Rz(yaw) Ry(pitch) Rx(roll)) and print the joint angles and the solver info.")
    ik.add_argument("--urdf", type=Path, help="robot description (default: the project's LWR 4+ with sweeper)")
    ik.add_argument("--frame", default="tool", help="frame to place (default tool)")
    ik.add_argument("--target", nargs=6, type=finite_float, required=True,
                    metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"))
    ik.add_argument("--seed-q", nargs="+", type=finite_float, help="joint angles to start from (default: the LWR's "
                                                             "elbow-up seed, or mid-range for other robots)")
    ik.add_argument("--json", action="store_true", help="print one JSON object")

    teach = sub.add_parser("teach", help="record scripted demonstrations and fit the GMR teacher",
                           description="Run demonstrations on a grid of trash starts over the region (both cores) "
                                       "and fit the task-parameterized GMR F(s, T); writes an .npz file.")
    teach.add_argument("--out", type=Path, help="teacher file to write (default: the package's teacher.npz)")
    teach.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    teach.add_argument("--grid", type=positive_int, default=5,
                       help="demonstrations per side of the grid (default 5: 25 demos)")
    teach.add_argument("--components", type=positive_int, default=20, help="Gaussian components (default 20)")
    teach.add_argument("--seed", type=seed_int, default=0, help="seed of the EM initialisation")
    teach.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    teach.add_argument("--json", action="store_true", help="print one JSON object")

    ev = sub.add_parser("eval", help="evaluate a policy over many seeded episodes",
                        description="Run N episodes drawn from --seed (start positions, objects) on both cores "
                                    "and print the success rate, per-episode results, safety counts and timing.")
    ev.add_argument("--policy", default="teacher", choices=POLICY_CHOICES)
    ev.add_argument("--episodes", type=positive_int, default=20)
    ev.add_argument("--seed", type=seed_int, default=0)
    ev.add_argument("--objects", default=["marker"], type=object_names,
                    help="comma-separated object names (drawn per episode)")
    ev.add_argument("--region", default="inside", choices=["inside", "outside", "all"],
                    help="where the starts are drawn: inside the region, in a ring around it, or both")
    ev.add_argument("--disturb-rate", type=non_negative_float, default=0.0, metavar="R",
                    help="pushes of the trash per second while the arm approaches it (0.5-3 s; each 3-6 cm in a "
                         "random direction, drawn from the seed); default 0: none")
    ev.add_argument("--teacher", type=Path, help="teacher file (default: the one shipped in the package)")
    ev.add_argument("--weights", type=Path, help="cnn or convrnn weights (default: the policy's model shipped "
                                                 "for each episode's object)")
    ev.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    ev.add_argument("--json", action="store_true", help="print one JSON object")

    ds = sub.add_parser("dataset", help="record datasets in the thesis' layout",
                        description="Datasets of recorded motions: DIR/<motion>/imgs/<i>.png, data.txt, motion.json.")
    ds_sub = ds.add_subparsers(dest="dataset_command", metavar="ACTION", required=True)
    gen = ds_sub.add_parser("generate", help="run the teacher in the simulator and record its motions",
                            description="Run the GMR teacher (true trash position) for --motions episodes with starts "
                                        "drawn from --seed, and record every camera frame with its data.txt row. "
                                        "Motions already complete in --out are kept (an interrupted run continues); "
                                        "a dataset of other settings there (--motions included) is refused.")
    gen.add_argument("--motions", type=positive_int, default=50, help="number of motions (default 50)")
    objs = gen.add_mutually_exclusive_group()
    objs.add_argument("--object", help="trash object (default marker)")
    objs.add_argument("--objects", type=object_names,
                      help="comma-separated trash objects, one per motion, balanced and shuffled "
                           "with --seed (e.g. sponge,paper_ball,bottle_cap,cardboard)")
    gen.add_argument("--out", type=Path, required=True, help="dataset folder")
    gen.add_argument("--overwrite", action="store_true",
                     help="replace the dataset in --out (else one of other settings is refused)")
    gen.add_argument("--seed", type=seed_int, default=0, help="seed of the start positions (default 0)")
    gen.add_argument("--region", default="inside", choices=["inside", "outside", "all"])
    gen.add_argument("--backgrounds", action="store_true",
                     help="also render every frame without the trash (DIR/<motion>/backgrounds/), for augmentation")
    gen.add_argument("--teacher", type=Path, help="teacher file (default: the one shipped in the package)")
    gen.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    gen.add_argument("--json", action="store_true", help="print one JSON object")

    rp = sub.add_parser("replay", help="replay a recorded joint path through the safety gate into the simulator",
                        description="Replay DIR/<motion> (data.txt) or a run's log.csv: the joint path is "
                                    "interpolated to 500 Hz, passed through the safety gate into the simulated arm, "
                                    "and the tracking error is reported.")
    rp.add_argument("recording", type=Path, help="a motion folder or a log.csv")
    rp.add_argument("--object", default="marker", help="trash object placed where the recording had it")
    rp.add_argument("--json", action="store_true", help="print one JSON object")

    tr = sub.add_parser("train", help="train the thesis' CNN on a recorded dataset (staged, resumable)",
                        description="The thesis' stages: FC layers on (true image position, s) -> F, conv layers on "
                                    "image -> position, then end to end. A checkpoint is written every epoch; rerunning "
                                    "the same command continues where it stopped. Writes weights.npz, curves.png, "
                                    "history.json and report.json into --out.")
    tr.add_argument("--data", type=Path, required=True, help="dataset folder (lwr dataset generate)")
    tr.add_argument("--out", type=Path, required=True, help="training folder (checkpoints, weights, curves)")
    tr.add_argument("--overwrite", action="store_true",
                    help="replace the training in --out (else one of other settings or data is refused)")
    tr.add_argument("--config", choices=["cpu", "thesis"], default="cpu",
                    help="cpu: 96x96, batch 32, every 2nd frame, few epochs (minutes here); thesis: 200x200, "
                         "batch 100, every frame, Table 2.3 (for a GPU)")
    tr.add_argument("--model", choices=["cnn", "convrnn"], default="cnn",
                    help="cnn: the thesis' main CNN (default); convrnn: its first network (Fig. 2.6), trained in "
                         "the steps position, fc, end_to_end (Table 2.2; cpu: 64x64, every 3rd frame)")
    tr.add_argument("--stages", help="comma-separated stages to run (default: all of the model's: cnn "
                                     "fc,conv,end_to_end; convrnn position,fc,end_to_end)")
    tr.add_argument("--position-epochs", type=non_negative_int, help="convrnn: override the position step's epochs")
    for flag, kind in (("--input-size", positive_int), ("--batch-size", positive_int),
                       ("--fc-epochs", non_negative_int), ("--fc-lr-every", positive_int),
                       ("--conv-epochs", non_negative_int),
                       ("--end-to-end-epochs", non_negative_int), ("--frame-stride", positive_int),
                       ("--n-validation", positive_int), ("--seed", seed_int), ("--threads", positive_int),
                       ("--device", torch_device)):
        tr.add_argument(flag, type=kind, help="override the configuration's value")
    tr.add_argument("--augment", choices=["none", "paste"],
                    help="none: the recorded frames as they are (default); paste: object crops cut from the "
                         "dataset pasted on its background frames (needs 'lwr dataset generate --backgrounds')")
    tr.add_argument("--heatmap-weight", type=non_negative_float,
                    help="cnn: weight of a heatmap term in the conv stage (cross-entropy of the soft-argmax "
                         "distribution against a Gaussian at the label; cpu default 0.01, 0 is the thesis' loss)")
    tr.add_argument("--heatmap-sigma-px", type=positive_float,
                    help="cnn: that Gaussian's sigma, pixels of a 200x200 frame")
    tr.add_argument("--e2e-position-weight", dest="end_to_end_position_weight", type=non_negative_float,
                    help="cnn: weight of a position MSE term kept in the end-to-end stage (cpu default 10, 0 is the "
                         "thesis' loss)")
    tr.add_argument("--json", action="store_true", help="print the report as one JSON object")

    sc = sub.add_parser("score", help="score a trained CNN on a recorded dataset (thesis Tables 3.1, 3.2)",
                        description="Run the CNN on every frame of DIR and print one JSON object "
                                    '{"training": {...}, "validation": {...}}: position error in pixels of a '
                                    "200x200 frame (horizontal, vertical) with accuracy by eq. (3.1), forcing-term "
                                    "error per term with accuracy by eq. (3.2). The split is the one 'lwr train' "
                                    "uses. Also saves the curve-fitting plots and the feature maps into --out.")
    sc.add_argument("--data", type=Path, required=True, help="dataset folder (lwr dataset generate, or a recording)")
    sc.add_argument("--weights", type=Path, help="weights file (default: the shipped model for the dataset's object)")
    sc.add_argument("--validation-only", action="store_true",
                    help="score every motion as validation (a dataset the model never saw)")
    sc.add_argument("--n-validation", type=positive_int, default=5, help="validation motions of the split (default 5)")
    sc.add_argument("--frame-stride", type=positive_int, default=1, help="score every k-th frame (default 1: all)")
    sc.add_argument("--out", type=Path, help="folder for the plots (default runs/score-<timestamp>/)")
    sc.add_argument("--overwrite", action="store_true", help="replace an earlier score's plots in --out")
    sc.add_argument("--json", action="store_true", help="print only the JSON object")

    pc = sub.add_parser("perceive", help="render one camera frame and locate the trash in it with the CNN",
                        description="Place the trash, render one frame in the simulator and print the true and the "
                                    "predicted position (pixels of a 200x200 frame, u horizontal) and the confidence.")
    pc.add_argument("--object", default="marker", help="trash object (default marker)")
    _add_trash_options(pc)
    pc.add_argument("--seed", type=seed_int, default=0, help="seed of the start when no position is given")
    pc.add_argument("--weights", type=Path, help="weights file (default: the shipped model for the object)")
    pc.add_argument("--json", action="store_true", help="print one JSON object")

    bench = sub.add_parser("bench", help="measure the latency of the control tick's parts",
                           description="Median and p99 of the IK step, the control tick without perception "
                                       "(DMP, IK, gate; an episode with no camera), the control tick, physics step, "
                                       "render and perception per frame of a cnn episode, "
                                       "with a bare Ruckig + Pinocchio baseline and a plain matrix product "
                                       "of the CNN's multiply-adds measured in the same run; perception at 200x200 "
                                       "input; the real-time factor of one cnn episode (30 Hz camera).")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def _progress_bar(total: int, desc: str, unit: str, quiet: bool, every: int = 1):
    from tqdm import tqdm

    bar = tqdm(total=total, unit=unit, desc=desc, disable=quiet, leave=False, mininterval=0.5, file=sys.stderr)

    def progress(k, n):
        if k % every == 0 or k == n:
            bar.update(k - bar.n)

    return bar, progress


def cmd_run(args) -> int:
    from perception.outputs import prepare_folder
    from safety import StopServer

    from .config import EpisodeConfig
    from .episode import DEFAULT_TEACHER, Stack, default_weights
    from .world.trash import trash_spec
    from .episode.events import after_end
    from .episode.recorder import OUTPUTS as RUN_OUTPUTS
    from .episode.task import trash_start
    from .world import Layout

    config = (EpisodeConfig.from_toml(args.config, duration=args.duration) if args.config
              else EpisodeConfig(**({"duration": args.duration} if args.duration is not None else {})))
    if config.duration > MAX_DURATION_S:
        raise ValueError(f"config file {args.config}: field 'duration' must be at most {MAX_DURATION_S:g} s, "
                         f"got {config.duration:g}")
    if args.no_video:
        config = replace(config, video=False)
    start = trash_start(Layout(), np.random.default_rng(args.seed), trash_xy=args.trash_xy, trash_rel=args.trash_rel)
    out = args.out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
    disturbances, faults = args.disturb, args.fault
    for option, events in (("--disturb", disturbances), ("--fault", faults)):
        late = [e for e in events if after_end(e.t, config)]
        if late:
            raise ValueError(f"{option}: time {late[0].t:g} s is after the episode's last control tick "
                             f"(duration {config.duration:g} s)")
    trash_spec(args.object)  # an unknown object is named before its weights are looked for
    stack = Stack(config, teacher_path=args.teacher or DEFAULT_TEACHER,
                  weights_path=args.weights or default_weights(args.policy, args.object), remote=args.remote_perception)
    # fail on a missing teacher or weights file, or on no perception server, before anything is written
    stack.policy(args.policy, start).close()
    prepare_folder(out, RUN_OUTPUTS, args.overwrite, "run")
    bar, progress = _progress_bar(config.n_ticks, "episode", "tick", args.json, every=250)

    def on_signal(signum, frame):  # a controlled stop, a complete log, then exit
        stack.stop(f"signal {signal.Signals(signum).name}")

    handlers = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with StopServer(on_stop=stack.stop):
            summary = stack.run(args.policy, args.object, start, out_dir=out, progress=progress,
                                meta={"seed": args.seed}, disturbances=disturbances, faults=faults,
                                realtime=args.realtime)
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        bar.close()
        stack.close()
    if args.json:
        print_json(summary)
    else:
        verdict = "trash in the dustpan" if summary["success"] else "trash NOT in the dustpan"
        stopped = f"; controlled stop: {summary['stop_reason']}" if summary["stop_reason"] else ""
        print(f"{summary['policy']} policy, {summary['object']}: {verdict}{stopped}; outputs in {out}/")
    return 0


def cmd_stop(args) -> int:
    from safety import press_stop

    if press_stop(args.reason):
        print("stop button pressed: the running controller acknowledged")
        return 0
    print("no running controller answered (is 'lwr run' running on this machine?)", file=sys.stderr)
    return 1


def cmd_teach(args) -> int:
    from .episode import DEFAULT_TEACHER
    from .tools.teaching import teach

    bar, progress = _progress_bar(args.grid ** 2, "demonstrations", "demo", args.json)
    try:
        report = teach(args.out or DEFAULT_TEACHER, per_side=args.grid, n_components=args.components,
                       seed=args.seed, workers=args.workers, progress=progress, overwrite=args.overwrite)
    finally:
        bar.close()
    if args.json:
        print_json(report)
    else:
        print(f"teacher fitted on {report['successful']}/{report['demonstrations']} demonstrations: "
              f"{report['teacher']}")
    return 0


def cmd_eval(args) -> int:
    from .episode import DEFAULT_TEACHER
    from .tools.evaluation import evaluate
    from .world.trash import trash_spec

    objects = args.objects
    for name in objects:
        trash_spec(name)
    bar, progress = _progress_bar(args.episodes, f"eval {args.policy}", "episode", args.json)
    try:
        result = evaluate(args.policy, args.episodes, args.seed, objects, region=args.region,
                          workers=args.workers, teacher_path=args.teacher or DEFAULT_TEACHER, progress=progress,
                          weights_path=args.weights, disturb_rate=args.disturb_rate)
    finally:
        bar.close()
    if args.json:
        print_json(result)
    else:
        s = result["safety"]
        print(f"{args.policy}: {result['successes']}/{len(result['episodes'])} episodes succeeded "
              f"({100 * result['success_rate']:.1f} %), region {args.region}; safety violations {s['violations']}, "
              f"stops {s['stops']}; {result['timing']['wall_time_s']:.0f} s")
        if result["disturbed_episodes"]:
            print(f"{result['disturbed_episodes']} episodes had the trash pushed (rate {args.disturb_rate}/s)")
    return 0


def cmd_ik(args) -> int:
    import pinocchio as pin

    from .ik import IK
    from .robot import LWR_URDF
    from .episode.task import NOMINAL_SEED

    urdf = args.urdf or LWR_URDF
    ik = IK.from_urdf(urdf, args.frame)
    x, y, z, roll, pitch, yaw = args.target
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    if args.seed_q is not None:
        if len(args.seed_q) != ik.nq:
            raise ValueError(f"--seed-q: {len(args.seed_q)} joint angles given, the robot has {ik.nq} joints")
        seed = np.array(args.seed_q)
    elif Path(urdf).resolve() == LWR_URDF.resolve():
        seed = NOMINAL_SEED
    else:
        seed = ik.posture
    q, info = ik.solve(T, seed)
    result = {"q": q.tolist(), "info": info.as_dict(), "frame": args.frame, "urdf": str(urdf)}
    if args.json:
        print_json(result)
    else:
        print("q =", " ".join(f"{v:.6f}" for v in q))
        print(f"converged={info.converged} position_error={info.position_error:.3g} m "
              f"orientation_error={info.orientation_error:.3g} rad iterations={info.iterations}")
    return 0 if info.converged else 1


def cmd_dataset(args) -> int:
    import time

    from .config import EpisodeConfig
    from .tools.datasets import DATASET_POLICY, generate
    from .episode import DEFAULT_TEACHER, require_policy_files

    teacher = args.teacher or DEFAULT_TEACHER
    require_policy_files(DATASET_POLICY, teacher, None)
    bar, progress = _progress_bar(args.motions, "motions", "motion", args.json)
    t0 = time.perf_counter()
    try:
        objects = args.objects or args.object or "marker"
        report = generate(args.out, args.motions, objects, args.seed, region=args.region,
                          backgrounds=args.backgrounds,
                          config=EpisodeConfig(video=False), workers=args.workers, teacher_path=teacher,
                          progress=progress, overwrite=args.overwrite)
    finally:
        bar.close()
    report["wall_time_s"] = time.perf_counter() - t0
    if args.json:
        print_json(report)
    else:
        print(f"{report['recorded']} motions recorded ({report['successful']} swept in), {report['kept']} kept, "
              f"{report['frames']} frames, in {report['wall_time_s']:.0f} s: {args.out}/")
    return 0


def cmd_replay(args) -> int:
    from .episode import Stack
    from .tools.replay import replay

    stack = Stack()
    try:
        report = replay(stack, args.recording, object_name=args.object)
    finally:
        stack.close()
    if args.json:
        print_json(report)
    else:
        j, c = report["joint_error_rad"], report["tool_error_m"]
        print(f"replayed {report['duration_s']:.2f} s: joint error max {j['max']:.4f} rad (rms {j['rms']:.4f}), "
              f"tool error max {1000 * c['max']:.1f} mm (rms {1000 * c['rms']:.1f}); "
              f"stop: {report['stop_reason'] or 'none'}")
    return 0


def _run_training(args, train, config_class, all_stages, names, model: str) -> dict:
    """The configuration from the options given (on the cpu or thesis preset), the stages, the run."""
    from perception.dataset import DatasetError

    overrides = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    config = config_class.thesis(**overrides) if args.config == "thesis" else config_class(**overrides)
    stages = [x.strip() for x in (args.stages or ",".join(all_stages)).split(",") if x.strip()]
    unknown = [x for x in stages if x not in all_stages]
    if unknown:
        raise ValueError(f"unknown {'' if model == 'cnn' else model + ' '}stage(s) {unknown}; "
                         f"known: {', '.join(all_stages)}")
    try:
        return train(args.data, args.out, config, stages=stages, progress=not args.json, overwrite=args.overwrite)
    except DatasetError as exc:
        raise ValueError(str(exc)) from None


def cmd_train(args) -> int:
    from perception.training.cnn import train
    from perception.training.cnn_config import STAGES, TrainConfig

    if args.model == "convrnn":
        return _train_convrnn(args)
    if args.position_epochs is not None:
        raise ValueError("--position-epochs is a convrnn setting (add --model convrnn)")
    names = ("input_size", "batch_size", "fc_epochs", "fc_lr_every", "conv_epochs", "end_to_end_epochs",
             "frame_stride", "n_validation", "seed", "threads", "device", "augment", "heatmap_weight",
             "heatmap_sigma_px", "end_to_end_position_weight")
    report = _run_training(args, train, TrainConfig, STAGES, names, "cnn")
    if args.json:
        print_json(report, default=str)
    else:
        m = report["metrics"]
        times = ", ".join(f"{k} {v['seconds']:.0f} s" for k, v in report["stages"].items())
        print(f"trained ({times}); validation: {json.dumps(m)}; weights {report['paths']['weights']}")
    return 0


def _train_convrnn(args) -> int:
    from perception.training.convrnn import train
    from perception.training.convrnn_config import STAGES, ConvRNNTrainConfig

    for flag, value in (("--conv-epochs", args.conv_epochs), ("--fc-lr-every", args.fc_lr_every),
                        ("--augment", args.augment), ("--heatmap-weight", args.heatmap_weight),
                        ("--heatmap-sigma-px", args.heatmap_sigma_px),
                        ("--e2e-position-weight", args.end_to_end_position_weight)):
        if value is not None:
            raise ValueError(f"{flag} is a cnn setting; the convrnn trains on the recorded frames as they are")
    names = ("input_size", "batch_size", "position_epochs", "fc_epochs", "end_to_end_epochs", "frame_stride",
             "n_validation", "seed", "threads", "device")
    report = _run_training(args, train, ConvRNNTrainConfig, STAGES, names, "convrnn")
    if args.json:
        print_json(report, default=str)
    else:
        times = ", ".join(f"{k} {v['seconds']:.0f} s" for k, v in report["stages"].items())
        accuracy = ", ".join(f"{a:.1f}" for a in report["forcing_accuracy"]["validation"] or [])
        print(f"convrnn trained ({times}); validation: {json.dumps(report['metrics'])}; forcing accuracy "
              f"{accuracy} %; weights {report['paths']['weights']}")
    return 0


def cmd_bench(args) -> int:
    from .tools.bench import run_benchmarks

    result = run_benchmarks()
    if args.json:
        print_json(result)
        return 0
    compared = result["perception_vs_matmul"]
    rows = dict(result, perception_locate_ms=compared["perception_ms"], matmul_same_multiply_adds_ms=compared["matmul_ms"])
    for name, r in rows.items():
        if isinstance(r, dict) and "median" in r:
            unit = name.rsplit("_", 1)[-1]
            print(f"{name[: -len(unit) - 1]:34s} median {r['median']:8.2f} {unit:2s}  p99 {r['p99']:8.2f} {unit}  (n={r['n']})")
    episode = result["episode"]
    print(f"{'real-time factor':34s} {result['realtime_factor']:.2f} ({episode['policy']} policy, "
          f"{episode['camera_fps']:g} Hz camera, {episode['perceptions']} of {episode['frames']} frames perceived)")
    print(f"{'perception / plain matmul':34s} {compared['ratio_median']:.2f} x ({compared['conv_multiply_adds'] / 1e6:.1f} M "
          f"multiply-adds at {compared['input_size']}x{compared['input_size']})")
    missed = [name for name, t in result["targets"].items() if not t["met"]]
    print(f"{'targets':34s} {'all met' if not missed else 'missed: ' + ', '.join(missed)}"
          f" (load average {result['load_average']['start'][0]:.1f} at the start)")
    return 0


def cmd_perception_server(args) -> int:
    from perception.shipped import shipped_weights

    from .episode import Stack, default_weights
    from .policies.remote import PerceptionServer

    if args.report_every < 1:
        raise ValueError(f"--report-every must be at least 1, got {args.report_every}")
    # the cnn ships a model per object; the others their marker model
    weights = args.weights or (shipped_weights(args.object) if args.policy == "cnn" else default_weights(args.policy))
    stack = Stack(weights_path=weights)
    server = PerceptionServer(args.endpoint, lambda: stack.policy(args.policy, None))
    signals = []

    def on_signal(signum, frame):  # finish the request in hand, then close the socket
        signals.append(signal.Signals(signum).name)

    handlers = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    print(f"perception server: {args.policy} policy ({weights}) listening on {server.endpoint}; "
          f"secret in {server.secret_path}; Ctrl-C to stop", flush=True)
    try:
        server.serve(lambda: bool(signals), log=lambda line: print(f"perception server: {line}", flush=True),
                     every=args.report_every)
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        server.close()
        stack.close()
    print(f"perception server stopped ({', '.join(signals)}): {server.summary()}", flush=True)
    return 0


def cmd_score(args) -> int:
    from perception.dataset import DatasetError
    from perception.scoring import score

    out = args.out or Path("runs") / datetime.now().strftime("score-%Y%m%d-%H%M%S")
    bar, progress = _progress_bar(0, "motions", "motion", False)
    try:
        def on_motion(k, n):
            bar.total = n
            progress(k, n)

        result = score(args.data, args.weights, validation_only=args.validation_only,
                       n_validation=args.n_validation, frame_stride=args.frame_stride, plots_dir=out,
                       progress=on_motion, overwrite=args.overwrite)
    except DatasetError as exc:
        raise ValueError(str(exc)) from None
    finally:
        bar.close()
    print_json(result, indent=None if args.json else 2)
    print(f"plots in {out}/", file=sys.stderr)
    return 0


def cmd_perceive(args) -> int:
    from perception import load_model, to_normalized
    from perception.inference import to_px200

    from .episode import Stack
    from .episode.task import trash_start
    from .world.trash import trash_spec

    trash_spec(args.object)
    stack = Stack()
    start = trash_start(stack.layout, np.random.default_rng(args.seed), trash_xy=args.trash_xy,
                        trash_rel=args.trash_rel)
    model = load_model(args.weights, object_name=args.object)
    try:
        world = stack.world(args.object)
        world.reset(stack.q_home, start)
        frame = world.render()
        true_px = to_px200(to_normalized(world.project(world.trash_position())))
    finally:
        stack.close()
    out = model.predict(frame, 1.0)
    result = {"true_px": true_px.tolist(), "pred_px": out.uv_px.tolist(), "confidence": out.confidence}
    if args.json:
        print_json(result)
    else:
        err = np.abs(out.uv_px - true_px)
        print(f"{args.object} at {start[0]:.3f}, {start[1]:.3f} m: true ({true_px[0]:.1f}, {true_px[1]:.1f}) px, "
              f"predicted ({out.uv_px[0]:.1f}, {out.uv_px[1]:.1f}) px (error {err[0]:.2f} / {err[1]:.2f} px of a "
              f"200x200 frame), confidence {out.confidence:.3f}")
    return 0


COMMANDS = {"run": cmd_run, "stop": cmd_stop, "ik": cmd_ik, "teach": cmd_teach, "eval": cmd_eval,
            "dataset": cmd_dataset, "replay": cmd_replay, "train": cmd_train, "bench": cmd_bench,
            "score": cmd_score, "perceive": cmd_perceive,
            "perception-server": cmd_perception_server}


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return COMMANDS[args.command](args)
    except ValueError as exc:  # user-facing mistakes: one clear line, no traceback
        print(f"lwr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the system refused a file or socket (e.g. no space, no permission): one line
        print(f"lwr {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM where parallel.Interrupted carries it (its signum)
        print(f"lwr {args.command}: interrupted" + (f" ({exc})" if str(exc) else ""), file=sys.stderr)
        return 128 + getattr(exc, "signum", signal.SIGINT)
    except RuntimeError as exc:
        from .tools.parallel import WorkerDied

        if not isinstance(exc, WorkerDied):
            raise
        print(f"lwr {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
