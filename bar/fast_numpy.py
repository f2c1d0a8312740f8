"""numpy's C functions for the control tick, without numpy's Python dispatch layer.

In numpy 2, ``np.copyto``, ``np.dot`` and ``np.count_nonzero`` first call a Python function
that collects the arguments for ``__array_function__`` overrides; on the tick's small arrays
that costs as much as the work (``np.copyto`` of a 12 × 5 table: 0.8 µs, of which 0.45 µs is
the dispatch). bar's hot path only ever passes plain ndarrays, so it calls the C functions
behind them. Another numpy layout gets the public functions: the same results, slower.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def _undispatched(public: Callable[..., Any]) -> Callable[..., Any]:
    """The C implementation behind a dispatched numpy function, else the function itself."""
    implementation = getattr(public, "_implementation", None)
    return implementation if callable(implementation) else public


copyto: Callable[..., None] = _undispatched(np.copyto)
"""``np.copyto(dst, src)`` on ndarrays."""
dot: Callable[..., Any] = _undispatched(np.dot)
"""``np.dot(a, b)`` on ndarrays."""
try:  # count_nonzero's public function is written in Python around this one
    from numpy._core.multiarray import count_nonzero as _count_nonzero
except ImportError:  # pragma: no cover - another numpy layout
    _count_nonzero = np.count_nonzero
count_nonzero: Callable[[np.ndarray], int] = _count_nonzero
"""``np.count_nonzero(a)`` of a whole ndarray."""
