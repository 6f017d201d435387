"""Files written atomically, and JSON encoding of results.

Every file the package writes (result files, figures, playback HTML, mounted
URDFs) goes through :func:`atomic_writer`: a temporary file beside the target,
flushed and ``fsync``-ed, then moved over it, so an interrupted write leaves the
old file (or none), never half of one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success move it over ``path``.

    The temporary file lives in the same directory (so :func:`os.replace` is
    atomic), is flushed and ``fsync``-ed before the rename, and is removed when
    the body raises (including ``KeyboardInterrupt``); the old ``path`` is then
    left untouched.

    Parameters
    ----------
    path
        The file to write; its directory is created when missing.
    mode
        ``"wb"`` (binary) or ``"w"`` (UTF-8 text).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode: expected 'wb' or 'w', got {mode!r}")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        kwargs = {"encoding": "utf-8", "newline": "\n"} if mode == "w" else {}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode(target))
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _sync_directory(target.parent)


def _file_mode(target: Path) -> int:
    """Permissions for a new file: the old file's, else 0o666 minus the umask."""
    try:
        return target.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _sync_directory(directory: Path) -> None:
    """fsync a directory so a rename in it survives a crash (best effort)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def jsonable(obj: Any) -> Any:
    """A copy of ``obj`` made of JSON types; NaN and ±inf become ``None``."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, bool) or obj is None or isinstance(obj, int | str):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return jsonable(obj.to_dict() if hasattr(obj, "to_dict") else dataclasses.asdict(obj))
    if isinstance(obj, _dt.date | _dt.time):
        return obj.isoformat()
    return str(obj)


def dumps(obj: Any) -> str:
    """JSON text of ``obj`` (through :func:`jsonable`), indented, ending with a newline."""
    return json.dumps(jsonable(obj), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as JSON, atomically; return the path."""
    with atomic_writer(path, "w") as fh:
        fh.write(dumps(obj))
    return Path(path)


def write_npz(path: str | os.PathLike[str], arrays: dict[str, np.ndarray]) -> Path:
    """Write arrays as a compressed ``.npz``, atomically; return the path."""
    with atomic_writer(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return Path(path)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write bytes to ``path`` atomically; return the path."""
    with atomic_writer(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 text to ``path`` atomically; return the path."""
    with atomic_writer(path, "w") as fh:
        fh.write(text)
    return Path(path)


__all__ = [
    "atomic_writer",
    "dumps",
    "jsonable",
    "write_bytes",
    "write_json",
    "write_npz",
    "write_text",
]
