"""Output folders and files: new, continued with the same settings, or refused before any work.

Every command that writes into `--out` calls `prepare_folder` (or `prepare_file`) before its work,
so a folder never mixes two outputs and an earlier output is never replaced unasked:

- a command's output in a folder is what matches its `owned` name patterns; a folder holding none
  (an empty one, or one with other files only) is new;
- a resumable output (a dataset, a training) records the settings that define it in a manifest
  (JSON, written atomically); the next call with the same settings continues it, one with other
  settings is refused with the fields that differ named;
- an output that cannot continue (a run, a score) is refused whenever one is there;
- with `overwrite`, the old output (only what `owned` matches) is removed first.

Here rather than in lwr_control because the training, in this package, uses it too (perception
never imports lwr_control).
"""
from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Callable, Sequence
from fnmatch import fnmatch
from pathlib import Path

HINT = "use --overwrite to replace it"


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> None:
    """`write(tmp)` to a temporary name beside `path`, then rename it into place: a crash never
    leaves a file that looks finished. The temporary name keeps the suffix (savefig and savez
    go by it)."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    write(tmp)
    os.replace(tmp, path)


def finite_number(value) -> bool:
    """Whether a value read from a file (JSON, TOML) is a finite number: not a bool, not an integer
    too large for a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def finite(obj):
    """obj with NaN and infinities as None, for strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def read_json_object(path: str | Path) -> dict:
    """The JSON object in a file; ValueError (one line, naming the file) if it is not valid JSON or no object."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: not a JSON object, but {type(doc).__name__}")
    return doc


def write_json(path: str | Path, obj, indent: int = 1, default=None) -> None:
    atomic_write(path, lambda p: p.write_text(json.dumps(obj, indent=indent, default=default) + "\n"))


def _make_folder(folder: Path, out: Path, option: str = "--out") -> None:
    """Make `folder` (`out` or its parent) if missing; one line naming `option` and `out` if it
    cannot be made or written into."""
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        raise ValueError(f"{option} {out} cannot be created: {existing} is a file")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{option} {out} cannot be created: {exc.strerror}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {out}: {folder} is not writable")


def _owned(folder: Path, owned: Sequence[str]) -> list[Path]:
    return [p for p in sorted(folder.iterdir()) if any(fnmatch(p.name, pattern) for pattern in owned)]


def _remove(paths: Sequence[Path]) -> None:
    for p in paths:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


def _flat(settings: dict, prefix: str = "") -> dict:
    """Nested settings as {"a.b": value}, so a difference names the innermost field."""
    out = {}
    for key, value in settings.items():
        if isinstance(value, dict) and value:
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _shown(value) -> str:
    return "(none)" if value is None else value if isinstance(value, str) else json.dumps(value)


def differences(old: dict, new: dict) -> list[str]:
    """'field old, not new' for every field whose value differs (missing ones as none)."""
    a, b = _flat(old), _flat(new)
    return [f"{k} {_shown(a.get(k))}, not {_shown(b.get(k))}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]


def _a(noun: str) -> str:
    return ("an " if noun[:1] in "aeiou" else "a ") + noun


# the file each command leaves in its --out, naming the command a folder belongs to
OTHER_COMMANDS = {"run.json": "lwr eval", "dataset.json": "lwr dataset generate",
                  "training.json": "lwr train", "log.csv": "lwr run", "gallery.json": "lwr gallery make",
                  "forcing_fit_validation.png": "lwr score"}


def prepare_folder(folder, owned: Sequence[str], overwrite: bool, what: str, manifest: str | None = None,
                   settings: dict | None = None) -> bool:
    """Make `folder` ready for a command's output before its work; True if it continues an earlier one.

    `owned`: name patterns of everything the command writes there, `manifest` among them when
    given; `what` names the output in messages ("run", "dataset"). A folder holding another
    command's output (OTHER_COMMANDS) is refused, with `overwrite` too. Without a manifest an earlier
    output is refused; with one (and its `settings`, JSON-serialisable) it is continued if they
    are equal and refused with the differing fields named otherwise. `overwrite` removes the
    earlier output instead. ValueError (one line) for a refusal or a folder that cannot be used.
    """
    folder = Path(folder)
    found = _usable(folder, owned)
    settings = None if settings is None else json.loads(json.dumps(settings))   # as the manifest reads back
    if found and overwrite:
        _remove(found)
    elif found and manifest is None:
        _refuse_earlier(folder, found, what)
    elif found:
        path = folder / manifest
        if not path.is_file():
            raise ValueError(f"--out {folder} holds {_a(what)} of unknown settings (no {manifest}); {HINT}")
        try:
            old = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"--out {folder}: {manifest} is not valid JSON ({exc}); {HINT}") from None
        changed = differences(old, settings) if isinstance(old, dict) else [f"{manifest} is not a JSON object"]
        if changed:
            raise ValueError(f"--out {folder} holds {_a(what)} with other settings ({'; '.join(changed)}); {HINT}")
        return True
    if manifest is not None:
        write_json(folder / manifest, settings)
    return False


def _usable(folder: Path, owned: Sequence[str]) -> list[Path]:
    """`folder` made if need be, refused if it holds another command's output; what of `owned` it holds."""
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"--out {folder} is a file, not a folder")
    for name, command in OTHER_COMMANDS.items():  # never mixed with, nor removed for, another command's output
        if (folder / name).is_file() and not any(fnmatch(name, pattern) for pattern in owned):
            raise ValueError(f"--out {folder} holds the output of {command} ({name}); give another folder")
    _make_folder(folder, folder)
    return _owned(folder, owned)


def _refuse_earlier(folder: Path, found: list[Path], what: str) -> None:
    names = ", ".join(p.name for p in found[:3]) + (", ..." if len(found) > 3 else "")
    raise ValueError(f"--out {folder} holds an earlier {what} ({names}); {HINT}")


def replaced_at_end(folder, owned: Sequence[str], overwrite: bool, what: str) -> list[Path]:
    """For a command that writes its whole output at its end: `folder` checked as prepare_folder does,
    an earlier output refused unless `overwrite`, and that output's paths, which the caller removes
    (`remove_stale`) only once its own output is in place: a run that fails keeps the earlier one."""
    folder = Path(folder)
    found = _usable(folder, owned)
    if found and not overwrite:
        _refuse_earlier(folder, found, what)
    return found


def remove_stale(earlier: Sequence[Path], written: Sequence[Path]) -> None:
    """Remove what of an earlier output (replaced_at_end) the new one did not write over."""
    kept = {Path(p) for p in written}
    _remove([p for p in earlier if p not in kept and (p.exists() or p.is_symlink())])


def prepare_file(path, overwrite: bool, option: str = "--out", suffix: str | None = None) -> Path:
    """Check that `path` can take a command's output file before its work: an existing file is
    refused unless `overwrite` (then the caller replaces it atomically, so a failed run keeps the
    old one); a folder there, a parent that cannot be made, or a name not ending in `suffix` (the
    one numpy's writers add) is one line naming `option`."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{option} {path} is a folder, not a file")
    if suffix is not None and path.suffix != suffix:
        raise ValueError(f"{option} {path}: give a name ending in {suffix} (the file numpy writes)")
    if path.exists() and not overwrite:
        raise ValueError(f"{option} {path} exists; {HINT}")
    _make_folder(path.parent, path, option)
    return path
