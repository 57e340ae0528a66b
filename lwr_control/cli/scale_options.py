"""The options that spread `lwr eval` and `lwr dataset generate` over machines: --shard, --backend,
--address (docs/scaling.md)."""
from __future__ import annotations

import argparse

from .common import parsed_by


def add_scale_options(p: argparse.ArgumentParser, unit: str) -> None:
    from ..tools.backends import BACKENDS
    from ..tools.shards import WHOLE, parse_shard

    g = p.add_argument_group("scale")
    g.add_argument("--shard", type=parsed_by(parse_shard), default=WHOLE, metavar="I/N",
                   help=f"run share I of N (I = 0..N-1): the {unit}s whose index modulo N is I, with the records "
                        f"they have in the whole run; the N shares together are the whole run")
    g.add_argument("--backend", default="local", choices=BACKENDS,
                   help="local: --workers processes here; ray: --workers Ray actors (pip install lwr-control[ray]), "
                        "on a local Ray instance or the cluster at --address")
    g.add_argument("--address", metavar="HOST:PORT",
                   help="with --backend ray: the Ray cluster's head (as 'ray start --head' prints it); "
                        "default: start a local Ray instance of --workers CPUs")


def backend_of(args):
    """The Backend the options name, checked before anything is written: --address without
    --backend ray, Ray missing, or an address where no Ray cluster can be joined is refused (the
    cluster is joined here, so a refusal leaves no output folder behind)."""
    from ..tools.backends import Backend

    if args.address is not None and args.backend != "ray":
        raise ValueError("--address is for --backend ray")
    if args.backend == "ray":
        from ..tools.ray_backend import join, require_ray

        ray = require_ray()
        if args.address is not None:
            join(ray, args.address)
    return Backend(args.backend, args.address)
