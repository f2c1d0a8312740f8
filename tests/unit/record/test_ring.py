"""The shared ring: rows go in order, a full ring says so, a second mapping sees them."""

from __future__ import annotations

import os

import numpy as np

from bar.record.ring import Ring


def test_rows_come_out_in_order_and_a_full_ring_refuses_more() -> None:
    ring = Ring.create(3, 4)
    reader = Ring.attach(os.dup(ring.fd), 3, 4)  # a second mapping, as the writer has
    try:
        for i in range(3):
            row = ring.claim()
            assert row is not None
            row[:] = [i, i, i, i]
            ring.commit()
        assert ring.claim() is None  # full: the producer is told, never waits
        assert reader.pending() == 3
        seen = [float(row[0]) for row in reader.read()]
        assert seen == [0.0, 1.0, 2.0]
        row = ring.claim()  # the slots are free again
        assert row is not None
        row[:] = 7.0
        ring.commit()
        (last,) = [row.copy() for row in reader.read()]
        np.testing.assert_array_equal(last, [7.0, 7.0, 7.0, 7.0])
        assert ring.written == 4 and reader.pending() == 0
    finally:
        reader.close()
        ring.close()
