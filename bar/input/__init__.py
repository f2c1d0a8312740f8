"""Operator input devices: Linux gamepads (evdev) and terminal keys."""

from bar.input.gamepad import GamepadPublisher, GamepadUnavailable, JoyState
from bar.input.keyboard import KEYS, KeyboardIntents, KeyboardUnavailable

__all__ = [
    "KEYS",
    "GamepadPublisher",
    "GamepadUnavailable",
    "JoyState",
    "KeyboardIntents",
    "KeyboardUnavailable",
]
