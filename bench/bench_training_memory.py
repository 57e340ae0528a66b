"""Peak memory and throughput of a CNN training on 10 and 100 motions, frames on disk (read per
batch) against frames in memory (docs/benchmarks.md, docs/datasets.md).

Run: .venv/bin/python bench/bench_training_memory.py --data DIR [--motions 10,100] [--json]
DIR holds at least the largest count of motions (either format). Each case trains in a child
process: the first N motions of DIR (linked into a temporary folder), the cpu configuration's
frames (96x96, every 2nd frame), one validation motion, the conv stage alone for one epoch. It
prints per case the peak resident memory of the child and its loader processes together (their
proportional set size, psutil, sampled every 0.1 s), the load time and the training's frames/s
(training frames / the epoch's seconds, which include the validation motion's evaluation), then
the 100/10 memory ratio of each store and the frames/s of disk against memory; the training
process' own peak (its ru_maxrss) beside it.
"""

import argparse
import contextlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]


def child(data: str, out: str, frames: str) -> None:
    """One training; its report's figures as one JSON line."""
    sys.path.insert(0, str(ROOT))
    from perception.training.cnn import train
    from perception.training.cnn_config import TrainConfig

    config = TrainConfig(conv_epochs=1, n_validation=1, frames=frames)
    report = train(data, out, config, stages=["conv"], progress=False)
    epoch = report["stages"]["conv"]["last"]
    print(json.dumps({"train_frames": report["samples"]["train"], "load_s": report["samples"]["load_seconds"],
                      "epoch_s": epoch["seconds"],
                      "main_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


def tree_pss(process: psutil.Process) -> int:
    """The proportional set size of `process` and its descendants: their resident bytes, a page
    shared by k of them counted 1/k in each (a plain sum of RSS counts the loader processes'
    copy-on-write pages once per process)."""
    total = 0
    for p in [process] + process.children(recursive=True):
        with contextlib.suppress(psutil.NoSuchProcess, psutil.AccessDenied):  # a loader that has just exited
            total += p.memory_full_info().pss
    return total


def measure(data: Path, motions: int, frames: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_memory_") as tmp:
        subset = Path(tmp) / "data"
        subset.mkdir()
        names = sorted(p.name for p in data.iterdir() if p.is_dir() and not p.name.startswith("."))
        if len(names) < motions:
            raise SystemExit(f"--data: {data} has {len(names)} motions, fewer than {motions}")
        for name in names[:motions]:
            (subset / name).symlink_to((data / name).resolve())
        cmd = [sys.executable, __file__, "--child", str(subset), str(Path(tmp) / "out"), frames]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        watched, peak = psutil.Process(proc.pid), 0
        while proc.poll() is None:
            try:
                peak = max(peak, tree_pss(watched))
            except psutil.NoSuchProcess:
                break
            time.sleep(0.1)
        out = proc.stdout.read()
        if proc.returncode != 0:
            raise SystemExit(f"the {frames} training on {motions} motions failed (exit {proc.returncode})")
        result = json.loads(out.strip().splitlines()[-1])
    return {"motions": motions, "frames": frames, "peak_rss_mb": round(peak / 2**20, 1),
            "main_maxrss_mb": round(result["main_maxrss_mb"], 1),
            "load_s": round(result["load_s"], 1), "epoch_s": round(result["epoch_s"], 1),
            "train_frames": result["train_frames"],
            "frames_per_s": round(result["train_frames"] / result["epoch_s"], 1),
            "wall_s": round(time.perf_counter() - t0, 1)}


def main() -> None:
    if sys.argv[1:2] == ["--child"]:
        return child(*sys.argv[2:5])
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, required=True, help="a dataset of at least the largest count of motions")
    p.add_argument("--motions", default="10,100", help="comma-separated motion counts (default 10,100)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args()
    counts = [int(n) for n in args.motions.split(",")]
    # each count's two stores one after the other, so they meet the machine's load alike
    rows = [measure(args.data, n, frames) for n in counts for frames in ("disk", "memory")]
    by = {(r["frames"], r["motions"]): r for r in rows}
    lo, hi = min(counts), max(counts)
    summary = {f"{frames}_rss_ratio_{hi}_{lo}": round(by[frames, hi]["peak_rss_mb"] / by[frames, lo]["peak_rss_mb"], 2)
               for frames in ("disk", "memory")}
    summary.update({f"disk_vs_memory_frames_per_s_{n}": round(by["disk", n]["frames_per_s"]
                                                              / by["memory", n]["frames_per_s"], 2) for n in counts})
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary, "cores": os.cpu_count()}))
        return
    for r in rows:
        print(f"{r['frames']:6s} {r['motions']:4d} motions: peak RSS {r['peak_rss_mb']:7.1f} MB (the training process "
              f"alone {r['main_maxrss_mb']:.0f} MB), load {r['load_s']} s, "
              f"{r['train_frames']} frames in {r['epoch_s']} s = {r['frames_per_s']} frames/s")
    print(", ".join(f"{k} {v}" for k, v in summary.items()) + f"; {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
