"""`lwr stop`: press the stop button of a running `lwr run`."""
from __future__ import annotations

import sys


def add(sub) -> None:
    stop = sub.add_parser("stop", help="press the stop button of a running 'lwr run' on this machine",
                          description="Ask a running 'lwr run' (same user, this machine, over a local socket) "
                                      "for a controlled stop. Exit 0 if a controller acknowledged, 1 if none runs.")
    stop.add_argument("--reason", default="stop button (lwr stop)", help="why; it appears in the run's log")


def run(args) -> int:
    from safety import press_stop

    if press_stop(args.reason):
        print("stop button pressed: the running controller acknowledged")
        return 0
    print("no running controller answered (is 'lwr run' running on this machine?)", file=sys.stderr)
    return 1
