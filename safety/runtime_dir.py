"""The folder of this user's for a component's sockets and secrets."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def user_runtime_folder(name: str) -> Path:
    """$XDG_RUNTIME_DIR/<name> where that is a folder this process may write, else <tmp>/<name>-<uid>."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isdir(runtime) and os.access(runtime, os.W_OK):
        return Path(runtime) / name
    return Path(tempfile.gettempdir()) / f"{name}-{os.getuid()}"
