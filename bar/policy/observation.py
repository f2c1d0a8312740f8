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

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from bar.fast_numpy import copyto
from bar.policy.errors import PolicyError
from bar.policy.metadata import ObservationTermSpec
from bar.policy.terms import (
    BaseAngularVelocity,
    BaseLinearVelocity,
    Frame,
    JointPosition,
    JointVelocity,
    LastAction,
    ObservationTerm,
    TermContext,
    VelocityCommand,
    build_term,
)

FRAME_FIELDS = ("position", "velocity", "last_action", "orientation", "angular_velocity",
                "velocity_command", "base_linear_velocity")
"""The Frame arrays a packed frame (:func:`packed_frame`) keeps in one buffer, in order."""

_COPIES: dict[type, str] = {
    BaseAngularVelocity: "angular_velocity",
    BaseLinearVelocity: "base_linear_velocity",
    JointPosition: "position",
    JointVelocity: "velocity",
    LastAction: "last_action",
    VelocityCommand: "velocity_command",
}
"""Built-in terms that only copy (part of) one Frame array: the packer gathers them all in
one ``np.take`` from a packed frame instead of calling each. Exact types only: a subclass
may compute something else."""


def packed_frame(n: int) -> tuple[Frame, NDArray[np.float64]]:
    """A Frame for ``n`` joints (at rest, upright) whose arrays are views of one buffer.

    The buffer is returned too; :meth:`ObservationPacker.bind_frame` uses it to gather the
    copying terms in one call. The arrays must be written in place (``[:] =``), never
    replaced.
    """
    sizes = (n, n, n, 4, 3, 3, 3)
    data = np.zeros(sum(sizes))
    views, start = {}, 0
    for name, size in zip(FRAME_FIELDS, sizes, strict=True):
        views[name] = data[start:start + size]
        start += size
    views["orientation"][0] = 1.0
    return Frame(**views), data  # type: ignore[arg-type]  # time keeps its default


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
        self._output_flat = flat
        self._current = flat if self._plain else np.zeros(self.current_dim)
        self._slices: list[NDArray[np.float64]] = []
        # History: the new output is one gather from [previous output | current values],
        # both float32 (``_stage``): each block takes the next block's previous values, the
        # newest block the current ones; after a reset every block takes the current ones.
        dim = self.dim
        self._stage = np.zeros(dim + self.current_dim, dtype=np.float32)
        self._stage_previous = self._stage[:dim]
        self._stage_current = self._stage[dim:]
        self._shift = np.zeros(dim, dtype=np.intp)
        self._fill = np.zeros(dim, dtype=np.intp)
        start = 0
        out_start = 0
        for term, spec in zip(self.terms, specs, strict=True):
            size = term.size
            span = slice(start, start + size)
            scale[span] = _per_value(spec, "scale", spec.scale, size)
            lo, hi = spec.clip_bounds()
            low[span], high[span] = lo, hi
            self._slices.append(self._current[span])
            values = dim + start + np.arange(size)
            for j in range(spec.history):
                block = slice(out_start + j * size, out_start + (j + 1) * size)
                self._fill[block] = values
                self._shift[block] = values if j == spec.history - 1 else \
                    np.arange(block.start, block.stop) + size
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
        self._bound: Frame | None = None
        self._gather: tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64],
                            NDArray[np.float64] | None] | None = None
        self._computed = self._calls
        self.pack_bound: Callable[[], None] | None = None
        """After :meth:`bind_frame`: pack the bound frame into :attr:`output`, no argument."""

    def bind_frame(self, frame: Frame, data: NDArray[np.float64]) -> None:
        """Pack ``frame`` (made by :func:`packed_frame`, ``data`` its buffer) in one pass.

        The copying terms become one ``np.take`` from ``data`` into a float64 work vector
        (joint positions less the default in one subtraction), the other terms compute into
        the same vector, then one clip, one scale and one cast into :attr:`output`. Other
        frames still pack term by term.
        """
        base = data.ctypes.data
        index = np.zeros(self.current_dim, dtype=np.intp)
        offset = np.zeros(self.current_dim)
        computed = []
        work = np.zeros(self.current_dim)
        start = 0
        for term in self.terms:
            size = term.size
            field = _COPIES.get(type(term))
            if field is None:
                computed.append((term.compute, work[start:start + size]))
            else:
                source = getattr(frame, field)
                first = (source.ctypes.data - base) // source.itemsize
                if not (source.base is data and 0 <= first < data.size):
                    raise PolicyError(f"frame.{field} is not a view of the packed frame")
                picks = term.index if isinstance(term, VelocityCommand) else np.arange(size)
                index[start:start + size] = first + picks
                if isinstance(term, JointPosition):
                    offset[start:start + size] = term.context.default_position
            start += size
        self._bound = frame
        self._computed = computed
        self._gather = (data, index, work, offset if offset.any() else None)
        self.pack_bound = self._compile(frame)

    def _compile(self, frame: Frame) -> Callable[[], None]:
        """:meth:`pack` for the bound ``frame`` as one closure over locals (no lookups).

        The scale stays in float64, in place, and ``np.copyto`` casts into the float32 ONNX
        input: a ufunc asked to cast into ``out`` allocates a buffer for it every call.
        """
        assert self._gather is not None
        data, index, work, offset = self._gather
        take = data.take
        computed = tuple(self._computed)
        low, high = self._clip if self._clip is not None else (None, None)
        scale = self._scale
        current = self._current
        shift = None if self._plain else self._shift_history
        subtract, maximum, minimum = np.subtract, np.maximum, np.minimum
        multiply = np.multiply

        def pack() -> None:
            take(index, None, work, "clip")  # mode: see PolicyEngine.set_state
            for compute, out in computed:
                compute(frame, out)
            if offset is not None:
                subtract(work, offset, work)
            if low is not None and high is not None:
                maximum(work, low, out=work)
                minimum(work, high, out=work)
            if scale is not None:
                multiply(work, scale, work)
            if shift is None:
                copyto(current, work)  # plain: the float32 ONNX input itself
            else:
                shift(work)

        return pack

    def pack(self, frame: Frame) -> NDArray[np.float32]:
        """Compute every term for ``frame``; return :attr:`output` (shape (1, dim))."""
        if self.pack_bound is None or frame is not self._bound:
            return self._pack_terms(frame)
        self.pack_bound()
        return self.output

    def reset(self) -> None:
        """Start a new episode: every term resets, history refills on the next step."""
        for term in self.terms:
            term.reset()
        self._fresh = True

    def _pack_terms(self, frame: Frame) -> NDArray[np.float32]:
        """:meth:`pack` term by term (a frame not bound with :meth:`bind_frame`)."""
        for compute, out in self._calls:
            compute(frame, out)
        current = self._current
        if self._clip is not None:
            np.clip(current, self._clip[0], self._clip[1], out=current)
        if self._scale is not None:
            np.multiply(current, self._scale, out=current)
        if not self._plain:
            self._shift_history()
        self._fresh = False
        return self.output

    def _shift_history(self, values: NDArray[np.float64] | None = None) -> None:
        """Shift each term's history by one block and write the current values last.

        Three calls whatever the terms: stage the previous output and ``values`` (default
        the current vector), gather the new output from the stage.
        """
        copyto(self._stage_previous, self._output_flat)
        copyto(self._stage_current, self._current if values is None else values)
        self._stage.take(self._fill if self._fresh else self._shift, None, self._output_flat,
                         "clip")
        self._fresh = False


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
