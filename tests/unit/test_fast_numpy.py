"""The tick's numpy functions give what numpy's public ones give, without the dispatch."""

from __future__ import annotations

import numpy as np
import pytest

from bar import fast_numpy


def test_copyto_dot_and_count_nonzero_agree_with_numpy() -> None:
    rng = np.random.default_rng(0)
    table = rng.normal(size=(12, 5))
    table[3, 2] = np.nan
    into, expected = np.zeros((12, 5)), np.zeros((12, 5))
    fast_numpy.copyto(into, table)
    np.copyto(expected, table)
    np.testing.assert_array_equal(into, expected)
    transposed = np.zeros((5, 12))
    fast_numpy.copyto(transposed, table.T)  # a strided source, as the state table's read
    np.testing.assert_array_equal(transposed, table.T)
    flat = rng.normal(size=60)
    assert fast_numpy.dot(flat, flat) == np.dot(flat, flat)
    assert fast_numpy.count_nonzero(table > 0) == np.count_nonzero(table > 0)


def test_on_numpy_2_they_skip_the_python_dispatcher() -> None:
    if int(np.__version__.split(".")[0]) < 2:  # pragma: no cover - this venv has numpy 2
        pytest.skip("numpy 1.x has no dispatcher to skip")
    assert fast_numpy.copyto is not np.copyto
    assert fast_numpy.copyto is np.copyto._implementation  # type: ignore[attr-defined]
    assert fast_numpy.dot is np.dot._implementation  # type: ignore[attr-defined]
