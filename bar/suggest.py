"""Did you mean …? The one rule bar uses to suggest a known name for a wrong one.

Every "unknown X" message (a key, a controller or runner type, a joint, a controller name,
an observation term, a CAN interface, a motor model) ends with the same suggestion, found
the same way:

1. the closest known name by :func:`difflib.get_close_matches` at :data:`CUTOFF` (a typo:
   ``stifness_limit`` → ``stiffness_limit``);
2. else the first known name that contains the given one, if it has at least
   :data:`MIN_PART` characters (a name given in part: ``zero_torque`` →
   ``zero_torque_controller``);
3. else none (``zzzzzzzz`` suggests nothing).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

MIN_PART = 3
"""A name shorter than this is not looked for inside known names (``a`` is in too many)."""
CUTOFF = 0.6
"""How alike (difflib's ratio, 0–1) a known name must be to be suggested: difflib's default,
which finds one- and two-letter typos in names of five letters or more."""


def closest(name: str, known: Iterable[str]) -> str | None:
    """The known name ``name`` most likely stands for, or None (see the module doc)."""
    candidates = list(known)
    close = difflib.get_close_matches(name, candidates, n=1, cutoff=CUTOFF)
    if close:
        return close[0]
    if len(name) < MIN_PART:
        return None
    return next((k for k in candidates if name in k), None)


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` to append to a message, or ``""`` when nothing is close."""
    match = closest(name, known)
    return f"; did you mean {match!r}?" if match is not None else ""
