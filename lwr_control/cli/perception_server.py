"""`lwr perception-server`: a camera-driven policy served to `lwr run --remote-perception`."""
from __future__ import annotations

import signal
from pathlib import Path

from .common import CAMERA_POLICIES, add_config_option, object_name, signals_call, sweep_config


def add(sub) -> None:
    from ..policies.remote import DEFAULT_ENDPOINT

    ps = sub.add_parser("perception-server", help="serve a camera-driven policy to 'lwr run --remote-perception'",
                        description="Host the perception (and forcing head) of a camera-driven policy in its own "
                                    "process, as in the thesis' server-client set-up: answers camera frames with "
                                    "the percept and the clock with the forcing terms over ZeroMQ on this machine. "
                                    "Serves one controller of this user: the first to present the secret it writes "
                                    "to a 0600 file (removed at exit), which 'lwr run' finds itself. "
                                    "Runs until Ctrl-C or SIGTERM.")
    ps.add_argument("--endpoint", default=DEFAULT_ENDPOINT,
                    help=f"where to listen: tcp://127.0.0.1:PORT or ipc://PATH (default {DEFAULT_ENDPOINT})")
    ps.add_argument("--policy", default="cnn", choices=CAMERA_POLICIES, help="the camera-driven policy (default cnn)")
    ps.add_argument("--weights", type=Path, help="network weights (default: the model shipped for --object)")
    ps.add_argument("--object", type=object_name, default="marker", help="trash object whose shipped weights to use (default marker)")
    add_config_option(ps)   # its [filter] and crop_render: the controller's --config must have the same
    ps.add_argument("--report-every", type=int, default=300, metavar="N",
                    help="print a progress line every N frames (default 300: 10 s of 30 Hz camera)")


def run(args) -> int:
    from perception.shipped import shipped_weights

    from ..episode import Stack, default_weights
    from ..policies.remote import PerceptionServer, hosted_settings

    if args.report_every < 1:
        raise ValueError(f"--report-every must be at least 1, got {args.report_every}")
    # the cnn ships a model per object; the others their marker model
    weights = args.weights or (shipped_weights(args.object) if args.policy == "cnn" else default_weights(args.policy))
    stack = Stack(sweep_config(args.config, video=False), weights_path=weights)
    server = PerceptionServer(args.endpoint, lambda: stack.policy(args.policy, None),
                              settings=hosted_settings(stack.config))
    signals = []

    def on_signal(signum, frame):  # finish the request in hand, then close the socket
        signals.append(signal.Signals(signum).name)

    print(f"perception server: {args.policy} policy ({weights}) listening on {server.endpoint}; "
          f"secret in {server.secret_path}; Ctrl-C to stop", flush=True)
    try:
        with signals_call(on_signal):
            server.serve(lambda: bool(signals), log=lambda line: print(f"perception server: {line}", flush=True),
                         every=args.report_every)
    finally:
        server.close()
        stack.close()
    print(f"perception server stopped ({', '.join(signals)}): {server.summary()}", flush=True)
    return 0
