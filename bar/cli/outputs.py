"""Files a command writes (``--record``, ``--plot``, ``--summary``): checked before the run.

:func:`check_output` is called before anything runs, so a destination that cannot be
written — a read-only folder, a path through a file, a directory given as the file — is a
usage error (exit 2) with nothing started. It probes for real (creating and removing a
file beside the destination) rather than trusting permission bits, which say nothing
about read-only mounts and everything is allowed to root. A destination that passes and
still fails at the end (``/dev/full``, a disk that filled up during the run) is reported
by the writer after the loop has stopped, and the command exits 1.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path

from bar.errors import BarError


class UsageError(BarError):
    """A command line that cannot work (``bar`` exits 2 with this message)."""


def check_output(path: str | Path, what: str) -> Path:
    """Raise :class:`UsageError` unless ``path`` can be written as ``what``; return it."""
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"cannot write the {what} {path}: it is a directory")
    if path.exists():
        mode = path.stat().st_mode
        if not (stat.S_ISREG(mode) or stat.S_ISCHR(mode)):  # /dev/null and the like are fine
            raise UsageError(f"cannot write the {what} {path}: not a regular file")
        try:
            with path.open("ab"):  # append: an existing file is not truncated by the check
                pass
        except OSError as exc:
            raise UsageError(f"cannot write the {what} {path}: {exc.strerror}") from None
        return path
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot write the {what} {path}: cannot create {folder}: "
                         f"{exc.strerror}") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".bar-write-check-", dir=folder)
    except OSError as exc:
        raise UsageError(f"cannot write the {what} {path}: {folder}: {exc.strerror}") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return path
