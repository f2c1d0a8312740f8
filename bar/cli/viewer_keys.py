"""The keys bar acts on in MuJoCo's viewer (``bar sim --viewer``).

**9 releases the support** of a floating base (``hardware.support``), as the script entry
``T:release`` does: the same :meth:`~bar.hardware.mujoco.MujocoHardware.release_support`,
so the summary's ``base.support_released_at_s`` says when (``support_released_by``:
``viewer key 9``). Why 9: every letter is already one of the viewer's own shortcuts (its
rendering and visualisation flags, ``mujoco.mjVISSTRING`` / ``mjRNDSTRING``), 0–5 toggle
geom groups, and 9 is the key unitree_mujoco uses for its elastic band.

The viewer calls :meth:`ViewerKeys.__call__` on its own thread with the key's GLFW code; the
release itself happens on the control thread, at the next control tick
(:meth:`ViewerKeys.after_write`, an ``after_write`` hook of the loop), so the physics is
never changed half-way through a step and the time recorded is the simulation's.
"""

from __future__ import annotations

import logging
import threading

from bar.hardware.base import Hardware, WatchesFloatingBase

RELEASE_KEY = ord("9")
"""GLFW's key code of 9 (GLFW codes printable keys by their ASCII upper-case character)."""

log = logging.getLogger(__name__)


class ViewerKeys:
    """The viewer's ``key_callback``, and the loop hook that acts on the keys pressed."""

    def __init__(self, hardware: Hardware) -> None:
        self._hardware = hardware
        self._release = threading.Event()
        self.messages: list[str] = []
        """What each handled key did, in order."""

    def __call__(self, keycode: int) -> None:
        """A key was pressed in the viewer (its thread): note what to do."""
        if keycode == RELEASE_KEY:
            self._release.set()

    def after_write(self, t: float) -> None:
        """Each control tick (the loop's thread): do what the keys asked for."""
        if not self._release.is_set():
            return
        self._release.clear()
        hw = self._hardware
        message = (hw.release_support(t, "viewer key 9") if isinstance(hw, WatchesFloatingBase)
                   else "key 9: no support to release on this hardware")
        self.messages.append(message)
        log.info("t = %.3f s: %s", t, message)
