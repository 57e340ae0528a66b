"""Seeded random and corrupt inputs: the readers raise only ValueError, one line naming the file; the
command line parses a value or refuses it naming the option; a sample of commands run end to end exit
0, 1 or 2 without a traceback. Slow: `make test-slow` (FUZZ_CASES below sets the counts)."""
import io
import json
import math
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from dmp import TaskParameterizedGMR
from lwr_control.cli import build_parser
from lwr_control.config import SweepConfig
from lwr_control.episode import DEFAULT_TEACHER
from lwr_control.tools.replay import load_joint_path
from perception.dataset import read_motion
from perception.shipped import SHIPPED_CONVRNN, shipped_weights
from perception.weights import META_KEY, load_npz

pytestmark = pytest.mark.slow
FUZZ_CASES = {"bytes": 60, "npz": 80, "options": 1500, "commands": 40}
VALUES = ["-1", "0", "-0", "1", "2.5", "1e308", "1e400", "-1e400", "nan", "inf", "-inf", "", " ", "abc",
          "99999999999999999999", "0x10", "1_000", "--", "3:0:0", "camera-freeze@1", "cuda", "cpu"]
TOML = "[episode]\nduration = 2.0\ncamera_fps = 30.0\nvideo = false\n"
LOG_HEADER = "t," + ",".join(f"q{i}_cmd" for i in range(1, 8)) + ",trash_x,trash_y,status"


def one_line_naming(exc: ValueError, path) -> None:
    message = str(exc)
    assert "\n" not in message and str(path) in message, message


def corrupt(rng: np.random.Generator, data: bytes) -> bytes:
    """Truncated, bytes flipped, bytes inserted, or random bytes of the same length."""
    kind = rng.integers(4)
    if kind == 0:
        return data[:rng.integers(len(data) + 1)]
    b = bytearray(data)
    if kind == 1:
        for i in rng.integers(0, max(len(b), 1), size=rng.integers(1, 9)):
            if b:
                b[i] = rng.integers(256)
        return bytes(b)
    if kind == 2:
        i = rng.integers(len(b) + 1)
        return bytes(b[:i]) + rng.bytes(int(rng.integers(1, 64))) + bytes(b[i:])
    return rng.bytes(len(b))


def sample_log(rows: int = 40) -> str:
    t = np.arange(rows) * 0.002
    lines = [f"{ti:.3f},0,-0.6,0,1.4,0,-1.1,-1.57,0.6,0.0,ok" for ti in t]
    return LOG_HEADER + "\n" + "\n".join(lines) + "\n"


def sample_motion(tmp_path):
    folder = tmp_path / "motion_base"
    folder.mkdir()
    data = np.zeros((6, 15))
    data[:, 0] = np.linspace(1.0, 0.9, 6)
    data[:, 1:8] = [0, -0.6, 0, 1.4, 0, -1.1, -1.57]
    data[:, 10:12] = [0.6, 0.0]
    np.savetxt(folder / "data.txt", data, delimiter=",")
    (folder / "motion.json").write_text(json.dumps({"camera_fps": 30.0, "object": "marker",
                                                    "trash_pixels": [[320.0, 240.0]] * 6}))
    return folder


def test_readers_refuse_corrupt_bytes_with_one_line(tmp_path):
    """Every file reader given seeded corruptions of a valid file: it reads it or raises a
    ValueError of one line that names the file."""
    rng = np.random.default_rng(7)
    motion = sample_motion(tmp_path)
    readers = [
        ("weights.npz", shipped_weights("marker").read_bytes(), load_npz),
        ("teacher.npz", DEFAULT_TEACHER.read_bytes(), TaskParameterizedGMR.load),
        ("config.toml", TOML.encode(), SweepConfig.from_toml),
        ("log.csv", sample_log().encode(), load_joint_path),
        ("data.txt", (motion / "data.txt").read_bytes(), None),
        ("motion.json", (motion / "motion.json").read_bytes(), None),
    ]
    cases = 0
    for name, data, reader in readers:
        for k in range(FUZZ_CASES["bytes"]):
            if reader is None:  # a file of a motion folder, read with the folder
                folder = tmp_path / f"{name}_{k}"
                folder.mkdir()
                for other in ("data.txt", "motion.json"):
                    (folder / other).write_bytes((motion / other).read_bytes())
                path = folder / name
                path.write_bytes(corrupt(rng, data))
                read = lambda p: (read_motion(p.parent, check_images=False), load_joint_path(p.parent))  # noqa: E731
            else:
                path = tmp_path / f"{k}_{name}"
                path.write_bytes(corrupt(rng, data))
                read = reader
            try:
                read(path)
            except ValueError as exc:
                one_line_naming(exc, path.parent if reader is None else path)
            cases += 1
    print(f"\nfuzz: {cases} corrupt files through {len(readers)} readers")


def _mutated_entry(rng, value):
    """An array that is wrong in one way: another shape, NaN, text, empty or an extreme scalar."""
    kind = rng.integers(6)
    if kind == 0:
        return rng.normal(size=tuple(int(n) for n in rng.integers(0, 4, size=rng.integers(0, 4))))
    if kind == 1:
        return np.full(np.shape(value), np.nan)
    if kind == 2:
        return np.array("text")
    if kind == 3:
        return np.zeros((0,))
    if kind == 4:
        return np.array(rng.choice([0, -1, 1e300, -1e300]))
    return np.asarray(value, dtype=float) * rng.choice([-1.0, 0.0, 1e200])


def _json_value(rng):
    return [0, -1, 10**9, 2.5, "x", None, True, [], {}, float("nan")][rng.integers(10)]


def test_npz_readers_refuse_wrong_entries_with_one_line(tmp_path):
    """Weights and teacher archives with an entry removed, replaced or mis-shaped, and weights whose
    recorded model class and configuration are wrong."""
    rng = np.random.default_rng(11)
    sources = [(shipped_weights("marker"), load_npz), (SHIPPED_CONVRNN, load_npz),
               (DEFAULT_TEACHER, TaskParameterizedGMR.load)]
    cases = 0
    for source, reader in sources:
        with np.load(source) as f:
            base = dict(f)
        for k in range(FUZZ_CASES["npz"]):
            arrays = dict(base)
            key = list(arrays)[rng.integers(len(arrays))]
            if key in (META_KEY, "format"):  # the text entries: the weights' model, the teacher's format
                key = META_KEY if META_KEY in arrays else key
            if key == "format":
                arrays[key] = np.array(["dmp.TaskParameterizedGMR/0", ""][rng.integers(2)])
            elif key == META_KEY:
                meta = json.loads(str(arrays[key]))
                field = ["class", "config", "input_size", "conv3_kernel", "n_robot", "extra"][rng.integers(6)]
                target = meta if field in ("class", "config") else meta["config"]
                target[field] = _json_value(rng)
                arrays[key] = np.array(json.dumps(meta))
            elif rng.random() < 0.2:
                del arrays[key]
            else:
                arrays[key] = _mutated_entry(rng, arrays[key])
            path = tmp_path / f"{source.stem}_{k}.npz"
            buffer = io.BytesIO()
            np.savez(buffer, **arrays)
            path.write_bytes(buffer.getvalue())
            try:
                reader(path)
            except ValueError as exc:
                one_line_naming(exc, path)
            cases += 1
    zip_path = tmp_path / "not_numpy.npz"  # a zip archive of something else
    with zipfile.ZipFile(zip_path, "w") as z:
        z.writestr("readme.txt", "hello")
    for reader in (load_npz, TaskParameterizedGMR.load):
        with pytest.raises(ValueError) as info:
            reader(zip_path)
        one_line_naming(info.value, zip_path)
        cases += 1
    print(f"\nfuzz: {cases} mutated archives")


def _options(parser):
    """(command path, parser) of every command and sub-command."""
    for action in parser._subparsers._group_actions:
        for name, sub in action.choices.items():
            if sub._subparsers is not None:
                yield from (([name] + path, p) for path, p in _options(sub))
            else:
                yield [name], sub


REQUIRED = {"--target": ["0.5", "0", "0.1", "0", "0", "0"], "--out": ["out"], "--data": ["data"]}


def test_every_option_parses_a_value_or_names_itself(capsys):
    """Random values for every option of every command: argparse accepts them, with every number
    finite, or exits 2 with one line naming the option."""
    rng = np.random.default_rng(3)
    parser = build_parser()
    commands = [(path, sub) for path, sub in _options(parser)
                if any(a.option_strings and a.nargs != 0 and a.dest != "help" for a in sub._actions)]
    cases = 0
    for _ in range(FUZZ_CASES["options"]):
        path, sub = commands[rng.integers(len(commands))]
        actions = [a for a in sub._actions if a.option_strings and a.nargs != 0 and a.dest != "help"]
        action = actions[rng.integers(len(actions))]
        n = action.nargs if isinstance(action.nargs, int) else 1
        values = [VALUES[i] for i in rng.integers(len(VALUES), size=n)]
        argv = list(path) + ["rec"] * len([a for a in sub._actions if not a.option_strings])
        for flag, default in REQUIRED.items():
            if flag != action.option_strings[-1] and any(flag in a.option_strings and a.required
                                                         for a in sub._actions):
                argv += [flag, *default]
        argv += [action.option_strings[-1]] + values  # last, so that a value such as "--" ends nothing else
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:
            err = capsys.readouterr().err.strip().splitlines()
            assert exc.code == 2 and err[-1].startswith(f"lwr {' '.join(path)}: error: "), (argv, err)
            assert action.option_strings[-1] in err[-1] or "expected" in err[-1], (argv, err)
        else:
            value = getattr(args, action.dest)
            flat = value if isinstance(value, list) else [value]
            assert all(math.isfinite(v) for v in flat if isinstance(v, float)), (argv, value)
        cases += 1
    print(f"\nfuzz: {cases} option values over {len(commands)} commands")


def _strict_json(text: str):
    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")

    return json.loads(text, parse_constant=refuse)


BAD = ["-1", "0", "nan", "inf", "", "abc", "1e400", "-inf", "1e308"]


def test_commands_given_random_values_exit_cleanly(tmp_path):
    """A seeded sample of whole commands with random values and corrupt files: exit 0, 1 or 2, no
    traceback, and --json output that a strict parser reads. Each value is a good one, or with
    probability 0.3 a bad one; good values are those that end quickly (short episodes, an empty
    dataset), so that every command ends quickly either way."""
    rng = np.random.default_rng(5)

    def pick(*good):
        return str(BAD[rng.integers(len(BAD))] if rng.random() < 0.3 or not good else good[rng.integers(len(good))])

    empty = tmp_path / "empty_dataset"
    empty.mkdir()
    files = {}
    for name, source in (("w.npz", shipped_weights("marker")), ("t.npz", DEFAULT_TEACHER),
                         ("c.toml", None), ("log.csv", None)):
        data = source.read_bytes() if source else (TOML if name == "c.toml" else sample_log()).encode()
        files[name] = []
        for k in range(5):
            path = tmp_path / f"{k}_{name}"
            path.write_bytes(data if k == 0 else corrupt(rng, data))
            files[name].append(str(path))
    out = str(tmp_path / "out")
    makers = [
        lambda: ["run", "--policy", "straight", "--no-video", "--json", "--out", out + "_run",
                 "--duration", pick("0.01", "0.05"), "--seed", pick("3", "4294967295"),
                 "--trash-rel", pick("0.5", "0.1"), pick("0.5", "0.9"), "--fault", f"camera-freeze@{pick('0.004')}"],
        lambda: ["run", "--policy", "teacher", "--no-video", "--json", "--duration", "0.01", "--out", out + "_t",
                 "--teacher", pick(*files["t.npz"])],
        lambda: ["run", "--policy", "straight", "--no-video", "--json", "--duration", "0.01", "--out", out + "_c",
                 "--config", pick(*files["c.toml"])],
        lambda: ["perceive", "--json", "--weights", pick(*files["w.npz"]), "--trash-xy", pick("0.6"), pick("0.0")],
        lambda: ["replay", "--json", pick(*files["log.csv"])],
        lambda: ["ik", "--json", "--target", *[pick("0.5", "0.1", "0") for _ in range(6)],
                 "--seed-q", *[pick("0.1") for _ in range(rng.integers(6, 9))]],
        lambda: ["eval", "--policy", "straight", "--json", "--episodes", pick(), "--workers", pick("1"),
                 "--disturb-rate", pick("0.5"), "--objects", pick("marker", ",")],
        lambda: ["teach", "--out", str(tmp_path / "teacher.npz"), "--json", "--grid", pick(),
                 "--components", pick("3"), "--seed", pick("1")],
        lambda: ["dataset", "generate", "--out", out + "_ds", "--json", "--motions", pick(), "--seed", pick("1")],
        lambda: ["train", "--data", str(empty), "--out", out + "_tr", "--json",
                 ["--input-size", "--batch-size", "--fc-epochs", "--frame-stride", "--seed", "--threads",
                  "--heatmap-weight", "--device"][rng.integers(8)], pick("1", "cuda", "cpu")],
        lambda: ["score", "--data", str(empty), "--json", "--out", out + "_sc",
                 "--frame-stride", pick("1"), "--n-validation", pick("1")],
    ]
    counts = {0: 0, 1: 0, 2: 0}
    for k in range(FUZZ_CASES["commands"]):
        argv = makers[k % len(makers)]()
        r = subprocess.run([sys.executable, "-m", "lwr_control.cli", *argv], capture_output=True, text=True,
                           timeout=300)
        assert "Traceback" not in r.stderr and r.returncode in counts, (argv, r.returncode, r.stderr[-2000:])
        if r.returncode == 2:
            assert r.stderr.strip().splitlines()[-1].startswith("lwr "), (argv, r.stderr)
        if r.returncode == 0 and "--json" in argv:
            _strict_json(r.stdout)
        counts[r.returncode] += 1
    print(f"\nfuzz: {sum(counts.values())} commands, exit codes {counts}")
