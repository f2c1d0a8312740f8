"""A ring of fixed-size float64 records in memory shared by two processes.

The control thread (the producer) copies a record's numbers into the next free slot and
moves the write count on; the writer process (the consumer) reads slots up to it and moves
the read count on. Neither ever waits for the other: a full ring tells the producer so
(:meth:`Ring.claim` returns None), and it drops the record.

The memory is an anonymous file (``memfd_create``; an unlinked temporary file where that is
missing) mapped by both processes, its descriptor passed to the writer process when it is
started. It has no name, so nothing is left behind in ``/dev/shm`` when either process is
killed, and no resource-tracker process is needed (as :mod:`multiprocessing.shared_memory`
would need).

Layout: a 64-byte header (int64 ``written``, int64 ``read``, both counts since the start),
then ``slots`` rows of ``width`` float64. Slot ``i % slots`` holds record ``i``.

Ordering: a slot's numbers must be visible to the other process before the count that
publishes them. x86-64 keeps stores in order; weaker CPUs (aarch64) need a barrier, and a
lock released and taken again is one (CPython's locks are atomics with release/acquire
semantics), so :meth:`Ring.commit` and the reader do that between the data and the count.
"""

from __future__ import annotations

import contextlib
import mmap
import os
import tempfile
import threading
from collections.abc import Iterator

import numpy as np

HEADER_BYTES = 64


def _anonymous_file(size: int) -> int:
    """A descriptor of ``size`` bytes of memory with no name (the writer process is handed
    a copy of it explicitly)."""
    try:
        fd = os.memfd_create("bar-record-ring")  # close-on-exec: no other child gets it
    except (AttributeError, OSError):
        with tempfile.TemporaryFile() as f:  # unlinked at once; the descriptor stays
            fd = os.dup(f.fileno())
    os.ftruncate(fd, size)
    return fd


class Ring:
    """A shared ring of ``slots`` float64 records of ``width`` numbers each.

    Make it with :meth:`create` in the producer, then :meth:`attach` to :attr:`fd` in the
    consumer.
    """

    def __init__(self, fd: int, slots: int, width: int) -> None:
        if slots < 1 or width < 1:
            raise ValueError(f"a ring needs at least one slot of one number, not "
                             f"{slots} x {width}")
        self.fd = fd
        self.slots = slots
        self.width = width
        self._mm = mmap.mmap(fd, HEADER_BYTES + slots * width * 8)
        self._counts = np.frombuffer(self._mm, dtype=np.int64, count=2)
        self._rows = np.frombuffer(self._mm, dtype=np.float64, count=slots * width,
                                   offset=HEADER_BYTES).reshape(slots, width)
        self._written = int(self._counts[0])
        self._fence = threading.Lock()
        self._fence.acquire()

    @classmethod
    def create(cls, slots: int, width: int) -> Ring:
        """A new ring, zeroed, in memory a child process can map (pass it :attr:`fd`)."""
        return cls(_anonymous_file(HEADER_BYTES + slots * width * 8), slots, width)

    @classmethod
    def attach(cls, fd: int, slots: int, width: int) -> Ring:
        """The ring another process created, from its descriptor."""
        return cls(fd, slots, width)

    def _barrier(self) -> None:
        self._fence.release()
        self._fence.acquire()

    # ------------------------------------------------------------------ producer
    def claim(self) -> np.ndarray | None:
        """The next free slot (a row to fill), or None when the ring is full."""
        if self._written - int(self._counts[1]) >= self.slots:
            return None
        return self._rows[self._written % self.slots]

    def commit(self) -> None:
        """Publish the slot :meth:`claim` returned (filled by now)."""
        self._barrier()
        self._written += 1
        self._counts[0] = self._written

    @property
    def written(self) -> int:
        """Records published so far."""
        return self._written

    # ------------------------------------------------------------------ consumer
    def pending(self) -> int:
        """Records published and not read yet."""
        return int(self._counts[0]) - int(self._counts[1])

    def read(self) -> Iterator[np.ndarray]:
        """Each record published and not read yet, oldest first; a slot is handed back to
        the producer once the next one is asked for (use a row before then)."""
        done = int(self._counts[1])
        end = int(self._counts[0])
        self._barrier()  # the rows are read after the count that published them
        while done < end:
            yield self._rows[done % self.slots]
            done += 1
            self._barrier()  # finished with the row before the producer may reuse it
            self._counts[1] = done

    def close(self) -> None:
        """Unmap (the descriptor is closed too)."""
        del self._counts, self._rows
        with contextlib.suppress(BufferError, ValueError):
            self._mm.close()
        with contextlib.suppress(OSError):
            os.close(self.fd)
