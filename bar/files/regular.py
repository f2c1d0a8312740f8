"""Reading an input file without ever blocking on it: regular files only.

A FIFO opened for reading blocks until a writer comes; a device (``/dev/zero``) never
ends. :func:`regular_file_problem` and :func:`read_regular_file` open without blocking
(``O_NONBLOCK``), ``fstat`` what was opened — so a path swapped after a check cannot slip
by — and refuse anything that is not a regular file, or larger than the limit.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_regular_file(path: str | Path, max_bytes: int) -> bytes:
    """The bytes of ``path``; OSError (with a plain ``strerror``) for anything else."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise OSError(errno.EISDIR, "Is a directory")
        if not stat.S_ISREG(info.st_mode):
            raise OSError(errno.EINVAL, f"{_kind(info.st_mode)}, not a regular file")
        if info.st_size > max_bytes:
            raise OSError(errno.EFBIG, f"larger than {max_bytes // (1024 * 1024)} MiB")
        chunks = []
        left = max_bytes + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        data = b"".join(chunks)
        if len(data) > max_bytes:
            raise OSError(errno.EFBIG, f"larger than {max_bytes // (1024 * 1024)} MiB")
        return data
    finally:
        os.close(fd)


def regular_file_problem(path: str | Path) -> str | None:
    """Why ``path`` is not a readable regular file (without blocking), or None."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    try:
        mode = os.fstat(fd).st_mode
    finally:
        os.close(fd)
    return None if stat.S_ISREG(mode) else f"{_kind(mode)}, not a regular file"
