"""Atomic file writes: write to a temporary file beside the target, fsync it, rename it over
the target, fsync the folder.

An interrupted run therefore never leaves a half-written checkpoint, metrics file or demo, and
a written file survives a power cut once the call returns. A process killed mid-write (SIGKILL
gives it no chance to clean up) leaves its temporary file behind; the next write to the same
target removes it.
"""

from __future__ import annotations

import os
import re
import secrets
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Union

PathType = Union[str, os.PathLike]


def _temporary_name(path: Path, suffix: str) -> Path:
    # The writer's pid in the name tells a leftover of a dead writer from a live one's file.
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp{suffix}")


def _remove_leftovers(path: Path) -> None:
    """Delete temporary files of ``path`` whose writing process no longer exists."""
    pattern = re.compile(rf"^\.{re.escape(path.name)}\.(\d+)\.[0-9a-f]{{8}}\.tmp")
    for candidate in path.parent.iterdir():
        match = pattern.match(candidate.name)
        if match is None or _alive(int(match.group(1))):
            continue
        try:
            candidate.unlink()
        except FileNotFoundError:  # another writer cleaned it first
            pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _fsync(path: Path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: PathType, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success it is renamed to ``path``.

    The file is created the way a plain ``open()`` creates one (mode 0666 less the umask), so
    the final file has the usual permissions. ``suffix`` lets writers that insist on an
    extension (``numpy.savez`` adds ``.npz``) keep it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_leftovers(path)
    tmp = _temporary_name(path, suffix)
    os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
        _fsync(path.parent, directory=True)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path: PathType, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def atomic_write_bytes(path: PathType, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
