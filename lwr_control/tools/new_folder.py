"""An output folder written whole or not at all: under a temporary name beside it, renamed when complete."""
from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path


def check_new_folder(out: Path, source: Path | None = None) -> None:
    """`out` can become a new folder: it does not exist, its parent does, and it lies neither inside the
    folder `source` it is made from nor around it (a copy into its own source would read itself)."""
    if out.exists() or out.is_symlink():
        raise ValueError(f"{out} exists; give a new folder")
    if not out.parent.is_dir():
        raise ValueError(f"{out}: its folder {out.parent} does not exist")
    if source is not None:
        check_apart(out, source, "the folder it is made from")


def check_apart(out: Path, source: Path, role: str) -> None:
    """`out` is neither the folder `source` (its `role`, in the message) nor inside it nor around it:
    an output written into what it reads, or around it, would mix with it."""
    a, b = Path(source).resolve(), Path(out).resolve()
    if a == b or a in b.parents or b in a.parents:
        where = "is" if a == b else "lies inside" if a in b.parents else "lies around"
        raise ValueError(f"{out}: {where} {source}, {role}; give a folder beside it")


def write_new_folder(out: Path, write: Callable[[Path], dict]) -> dict:
    """`write(tmp)` into a temporary folder beside `out`, renamed to `out` when it returns (removed if
    it raises); its report."""
    check_new_folder(out)
    tmp = out.parent / f".{out.name}.partial"
    if tmp.exists():   # left by an interrupted export or import: it never became a dataset
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        report = write(tmp)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {"out": str(out), **report}
