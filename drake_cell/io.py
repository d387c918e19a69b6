"""Writing outputs so that an interrupted run never leaves a half-written file behind."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Writes data to a temporary file beside ``path``, then renames it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; results are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json(path: str | Path, obj) -> Path:
    """Atomically writes ``obj`` as indented JSON."""
    return write_atomic(path, json.dumps(obj, indent=2) + "\n")


def merge_json(path: str | Path, entries: dict) -> dict:
    """Updates the JSON object in ``path`` (created if missing) with ``entries``, atomically."""
    path = Path(path)
    current = json.loads(path.read_text()) if path.is_file() else {}
    current.update(entries)
    write_json(path, current)
    return current
