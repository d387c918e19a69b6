"""Writing outputs so that an interrupted run never leaves a half-written file or folder behind."""

from __future__ import annotations

import contextlib
import ctypes
import errno
import glob
import json
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path

from drake_cell.errors import DrakeCellError


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Writes data to a temporary file beside ``path``, then renames it into place. A path that exists and is not
    a regular file (a device such as /dev/stdout, a pipe) is written directly: a rename would replace it. A
    failed write is a DrakeCellError naming the path."""
    path = Path(path)
    payload = data.encode() if isinstance(data, str) else data
    try:
        if path.exists() and not path.is_file():
            with open(path, "wb") as f:
                f.write(payload)
            return path
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(payload)
            os.chmod(tmp, 0o644)  # mkstemp makes it private; results are for everyone to read
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as e:
        raise DrakeCellError(f"{path}: cannot write ({e.strerror or e})") from None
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


def check_distinct(output: str | Path, *inputs: str | Path) -> None:
    """DrakeCellError if the output path is one of the inputs (writing it would overwrite that input)."""
    out = Path(output).resolve()
    for given in inputs:
        if Path(given).resolve() == out:
            raise DrakeCellError(f"{output}: the output is also an input ({given}); expected another path")


def check_writable(path: str | Path, folder: bool = False) -> Path:
    """``path`` if a file (or, with ``folder``, a folder) can be written there; DrakeCellError naming it otherwise.

    Checked before any work, without leaving anything behind: the path is not a folder (not a file, for a
    folder), and the folder it goes in exists (a missing one is a typo more often than a wish: it is not
    created) and takes a new file.
    """
    path = Path(path)
    if folder and path.exists() and not path.is_dir():
        raise DrakeCellError(f"{path}: expected a folder, it is a file")
    if not folder and path.is_dir():
        raise DrakeCellError(f"{path}: expected a file name, it is a folder")
    above = Path(os.path.abspath(path)).parent
    if not above.exists():
        raise DrakeCellError(f"{path}: no folder {above} to write it in (create it first)")
    if not above.is_dir():
        raise DrakeCellError(f"{path}: {above} is a file, not a folder")
    try:
        with tempfile.TemporaryFile(dir=above):
            pass
    except OSError as e:
        raise DrakeCellError(f"{path}: cannot write in {above} ({e.strerror or e})") from None
    return path


@contextlib.contextmanager
def replaced_folder(path: str | Path, marker: str) -> Iterator[Path]:
    """A new, empty folder beside ``path`` to fill; when the block ends, it takes the place of ``path`` in one
    step, so that ``path`` is always the complete earlier folder or the complete new one. On an error or an
    interrupt the new folder is removed and ``path`` is left as it was.

    An existing folder is replaced only if it holds ``marker`` (an earlier run's) or no subfolder; entries of
    it that the new one lacks (another tool's file beside the results) are copied into the new one.
    """
    path = Path(path)
    check_writable(path, folder=True)
    if path.is_dir() and not (path / marker).exists() and any(p.is_dir() for p in path.iterdir()):
        raise DrakeCellError(f"{path}: a folder with subfolders but no {marker}: not one to replace")
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(path)
    new = Path(tempfile.mkdtemp(dir=path.parent, prefix=_prefix(path), suffix=".partial"))
    try:
        yield new
        os.chmod(new, 0o755)  # mkdtemp makes it private; results are for everyone to read
        if path.is_dir():
            for entry in path.iterdir():
                if not (new / entry.name).exists():
                    (shutil.copytree if entry.is_dir() else shutil.copy2)(entry, new / entry.name)
        _swap(new, path)  # ``new`` now holds the earlier folder, if there was one
    finally:
        shutil.rmtree(new, ignore_errors=True)


def _prefix(path: Path) -> str:
    """The name's start of a folder that a run fills beside ``path``: the run's pid in it, so that a later run
    can tell a folder left by a run that was killed (SIGKILL, a lost machine) from one still being filled."""
    return f".{path.name}.{os.getpid()}."


def _remove_stale(path: Path) -> None:
    """Removes the partial folders beside ``path`` left by runs that are no longer alive (see _prefix). A stale
    ``.old`` folder is kept: a run killed between _swap's two renames left the earlier results in it."""
    for entry in path.parent.glob(f".{glob.escape(path.name)}.*.partial"):
        pid = entry.name[len(path.name) + 2 :].split(".")[0]
        if not (entry.is_dir() and pid.isdigit()):
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(entry, ignore_errors=True)
        except PermissionError:  # alive, another user's
            pass


def _swap(new: Path, path: Path) -> None:
    """Puts the folder ``new`` at ``path``, and the folder that was there (if any) at ``new``."""
    if not path.exists():
        os.rename(new, path)
        return
    if _exchange(new, path):
        return
    old = Path(tempfile.mkdtemp(dir=path.parent, prefix=_prefix(path), suffix=".old"))
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})  # no Ctrl-C between the two renames
    try:
        os.replace(path, old)
        os.rename(new, path)
        os.rename(old, new)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


AT_FDCWD = -100
RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Exchanges two paths atomically (Linux's renameat2 with RENAME_EXCHANGE); False where the OS or the
    file system lacks it."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    if renameat2(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))
