"""`lwr`: the command-line launcher of the sweeping stack; one module per command (add, run)."""
from __future__ import annotations

import argparse
import signal
import sys
import tomllib
from importlib import import_module, metadata
from pathlib import Path

# command -> its module in this package, imported when needed: `lwr stop`, the stop button, loads
# only its own (well under a second), not the whole stack (seconds: torch, MuJoCo, ...)
COMMANDS = {"run": "run", "perception-server": "perception_server", "stop": "stop", "ik": "ik", "teach": "teach",
            "eval": "evaluate", "dataset": "dataset", "replay": "replay", "train": "train", "score": "score",
            "perceive": "perceive", "bench": "bench", "gallery": "gallery", "camera-check": "camera_check",
            "sort-detector": "sort_detector"}
DISTRIBUTION = "lwr-deep-dmp-sweep"


def package_version() -> str:
    """The installed package's version; run from a source tree that is not installed, pyproject.toml's."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
        return tomllib.loads(pyproject.read_text())["project"]["version"]


def command_module(name: str):
    return import_module(f".{COMMANDS[name]}", __name__)


def build_parser(commands=tuple(COMMANDS)) -> argparse.ArgumentParser:
    from .common import EPILOG, Parser

    parser = Parser(
        prog="lwr", epilog=EPILOG,
        description="Vision-guided DMP sweeping with a simulated KUKA LWR 4+: run episodes, solve IK, benchmark.")
    parser.add_argument("--version", action="version", version=f"lwr {package_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name in commands:
        command_module(name).add(sub)
    return parser


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(("stop",) if argv[:1] == ["stop"] else tuple(COMMANDS))
    args, unknown = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    name = args.command_prog   # common.Parser's
    if unknown:   # told by the command they were given to, not by `lwr` itself
        print(f"{name}: error: unrecognized arguments: {' '.join(unknown)} (see '{name} --help')", file=sys.stderr)
        return 2
    try:
        return command_module(args.command).run(args)
    except ValueError as exc:  # user-facing mistakes: one clear line, no traceback
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of stdout left (e.g. `lwr ik --list-robots | head`): no error to tell
        sys.stdout = None  # nothing more reaches the closed pipe, not even the interpreter's final flush
        return 0
    except OSError as exc:  # the system refused a file or socket (e.g. no space, no permission): one line
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM where parallel.Interrupted carries it (its signum)
        print(f"{name}: interrupted" + (f" ({exc})" if str(exc) else ""), file=sys.stderr)
        return 128 + getattr(exc, "signum", signal.SIGINT)
    except RuntimeError as exc:
        from ..tools.parallel import WorkerDied

        if not isinstance(exc, WorkerDied):
            raise
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
