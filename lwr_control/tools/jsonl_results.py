"""DIR/episodes.jsonl: one JSON line per finished episode (or motion), written as it ends, so a
crash or a kill loses only the episodes still running and `--resume` runs only the others.

Each line is flushed and synced to disk as it is written. A line cut short by a crash (the last
one, without its newline or not valid JSON) is dropped and cut from the file, so its episode runs
again and the next line starts on a line of its own. An index written twice (a dataset motion
recorded again) counts by its last line.

The folder's manifest (`manifest`, e.g. run.json) records the settings first; continuing a folder
is allowed only with the same settings, and a folder holding another command's output is refused
by name (perception/outputs.py prepare_folder).
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

from perception.outputs import HINT, finite, prepare_folder, write_json

EPISODES = "episodes.jsonl"


def read_records(path: str | Path, indices=None, seed: int | None = None) -> dict[int, dict]:
    """{index: record} of the file's complete lines; a cut-short last line is removed from the file.
    With `indices` (the whole run's, every shard's: shards may share a folder), a line of any other
    index is refused by number: it would be counted in the summary of a run it is not part of; so
    is one of another `seed`, whose "success" is not true or false, or that holds a NaN or an
    infinity, which RecordWriter never writes (a hand's edit)."""
    path = Path(path)
    if not path.is_file():
        return {}
    data = path.read_bytes()
    records, good = {}, 0
    for number, line in enumerate(data.splitlines(keepends=True), 1):
        finite_only = True
        try:
            record = json.loads(line, parse_constant=_not_finite, parse_float=_finite_float)
        except (json.JSONDecodeError, UnicodeDecodeError):
            record = None
        except _NotFinite:
            record, finite_only = None, False
        if not line.endswith(b"\n"):   # only the last line can lack its end: a crash cut its write short
            break
        if not finite_only:
            raise ValueError(f"{path}: line {number} holds a number that is not finite (NaN or infinity), which "
                             f"no run writes (a hand's edit?); {HINT}")
        if not isinstance(record, dict) or "index" not in record:
            raise ValueError(f"{path}: line {number} is not a record of a run (a JSON object with an 'index'; "
                             f"only a crash's last line may be cut short); {HINT}")
        _check_record(f"{path}: line {number}", record, indices, seed)
        records[int(record["index"])] = record
        good += len(line)
    if good < len(data):
        os.truncate(path, good)
    return records


class _NotFinite(ValueError):
    """A NaN or an infinity in a line: RecordWriter writes them as null."""


def _not_finite(name: str):
    raise _NotFinite(name)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):   # e.g. 1e999
        raise _NotFinite(text)
    return value


def _check_record(where: str, record: dict, indices, seed: int | None) -> None:
    """A line that belongs to this run (read_records), or a ValueError naming it at `where`."""
    index = record["index"]
    if isinstance(index, bool) or not isinstance(index, int) or (indices is not None and index not in indices):
        span = "" if indices is None else f" (0 to {len(indices) - 1})"
        raise ValueError(f"{where}: index {index!r} is not an episode of this run{span}; {HINT}")
    if seed is not None and record.get("seed") != seed:
        raise ValueError(f"{where}: seed {record.get('seed')!r}, not this run's {seed}; {HINT}")
    if "success" in record and not isinstance(record["success"], bool):
        raise ValueError(f"{where}: 'success' is {record['success']!r}, not true or false; {HINT}")


def summarised(summarise, records: dict[int, dict], out, *args) -> dict:
    """summarise(the records in index order, *args). Where they were read back from `out`'s file (a
    resumed or sharded run), one that lacks a field or holds one of another type (a hand's edit:
    read_records checks the index, seed and success only) is named by the file, in one line."""
    try:
        return summarise([records[i] for i in sorted(records)], *args)
    except (KeyError, TypeError, AttributeError) as exc:
        if out is None:
            raise
        raise ValueError(f"{Path(out) / EPISODES}: a line lacks a field of a record or holds one of another "
                         f"kind ({type(exc).__name__}: {exc}); {HINT}") from None


class RecordWriter:
    """Appends one JSON line per record to `path`, each on disk before the call returns (NaN and
    infinities as null: strict JSON)."""

    def __init__(self, path: str | Path):
        self._file = open(path, "a", encoding="utf-8")

    def write(self, record: dict) -> None:
        self._file.write(json.dumps(finite(record), allow_nan=False) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def store_records(stream, n: int, out: Path | None, record_of, records: dict, progress=None) -> None:
    """Put record_of(position, result) of every (position, result) of `stream` into `records` by
    its index, each also a line of out/episodes.jsonl (out None: none) as it comes; progress(k, n)."""
    writer = RecordWriter(Path(out) / EPISODES) if out is not None else None
    try:
        for k, (position, result) in enumerate(stream, 1):
            record = record_of(position, result)
            records[record["index"]] = record
            if writer is not None:
                writer.write(record)
            if progress:
                progress(k, n)
    finally:
        if writer is not None:
            writer.close()


def prepare_results(folder: Path, owned, manifest: str, settings: dict, resume: bool, overwrite: bool,
                    what: str) -> None:
    """Make `folder` ready: with `resume`, continue an output of the same settings (or start one);
    else refuse an earlier output unless `overwrite` removes it. The manifest is written first."""
    folder = Path(folder)
    if resume:
        prepare_folder(folder, owned, False, what, manifest, settings)
        return
    prepare_folder(folder, owned, overwrite, what)
    write_json(folder / manifest, json.loads(json.dumps(settings)))
