"""Pack observation terms into the policy's input vector, in the declared order.

Layout: for each term in order, ``history`` blocks of ``size`` values, oldest first (the
newest step is the last block). Each step every term writes its raw values into one
*current* vector; that vector is clipped and scaled in two whole-vector operations; then
each term's history is shifted by one block and the new block written. Terms without
history are written straight into the output, so a policy without history packs with no
copy at all. After :meth:`ObservationPacker.reset` the first step fills every history
block with its values (as IsaacLab's circular buffer does).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from bar.policy.errors import PolicyError
from bar.policy.metadata import ObservationTermSpec
from bar.policy.terms import Frame, ObservationTerm, TermContext, build_term


class ObservationPacker:
    """Builds every term once; :meth:`pack` fills a preallocated float32 vector."""

    def __init__(self, specs: Sequence[ObservationTermSpec], context: TermContext) -> None:
        self.terms: list[ObservationTerm] = [build_term(s, context) for s in specs]
        sizes = [t.size for t in self.terms]
        self.current_dim = int(sum(sizes))
        self.dim = int(sum(s * spec.history for s, spec in zip(sizes, specs, strict=True)))
        self.needs_imu = any(t.needs_imu for t in self.terms)
        self.needs_base_velocity = any(t.needs_base_velocity for t in self.terms)
        scale = np.ones(self.current_dim)
        low = np.full(self.current_dim, -np.inf)
        high = np.full(self.current_dim, np.inf)
        self._plain = all(spec.history == 1 for spec in specs)
        self.output = np.zeros((1, self.dim), dtype=np.float32)
        """The packed vector, shaped (1, dim) for the ONNX input; reused every step."""
        flat = self.output[0]
        self._current = flat if self._plain else np.zeros(self.current_dim)
        self._slices: list[NDArray[np.float64]] = []
        self._history: list[tuple[NDArray[np.float32], NDArray[np.float64], int]] = []
        start = 0
        out_start = 0
        for term, spec in zip(self.terms, specs, strict=True):
            size = term.size
            span = slice(start, start + size)
            scale[span] = _per_value(spec, "scale", spec.scale, size)
            lo, hi = spec.clip_bounds()
            low[span], high[span] = lo, hi
            self._slices.append(self._current[span])
            block = flat[out_start:out_start + size * spec.history]
            self._history.append((block, self._current[span], size))
            start += size
            out_start += size * spec.history
        self.labels = [
            (spec.name, term.size, spec.history) for term, spec in zip(self.terms, specs,
                                                                         strict=True)
        ]
        self._scale = scale if not np.all(scale == 1.0) else None
        self._clip = (low, high) if np.isfinite(low).any() or np.isfinite(high).any() else None
        self._calls = [(t.compute, out) for t, out in zip(self.terms, self._slices, strict=True)]
        self._fresh = True

    def reset(self) -> None:
        """Start a new episode: every term resets, history refills on the next step."""
        for term in self.terms:
            term.reset()
        self._fresh = True

    def pack(self, frame: Frame) -> NDArray[np.float32]:
        """Compute every term for ``frame``; return :attr:`output` (shape (1, dim))."""
        for compute, out in self._calls:
            compute(frame, out)
        current = self._current
        if self._clip is not None:
            np.clip(current, self._clip[0], self._clip[1], out=current)
        if self._scale is not None:
            np.multiply(current, self._scale, out=current)
        if not self._plain:
            fresh = self._fresh
            for block, values, size in self._history:
                if fresh:
                    block.reshape(-1, size)[:] = values
                else:
                    block[:-size] = block[size:]
                    block[-size:] = values
        self._fresh = False
        return self.output


def _per_value(spec: ObservationTermSpec, key: str, value: float | list[float],
               size: int) -> NDArray[np.float64] | float:
    if isinstance(value, list):
        if len(value) != size:
            raise PolicyError(
                f"observation term {spec.name}: {key} has {len(value)} values; the term has "
                f"{size}"
            )
        return np.asarray(value, dtype=float)
    return float(value)
