"""Gamepad buttons → operator intents, with the seed's combo rules.

* A single-button binding fires on the press of that button.
* A combo fires once, on the press that completes it (either button may come first).
* A button that is part of a complete, held combo fires no single-button intent.
"""

from __future__ import annotations

from collections.abc import Sequence

from bar.modes.params import JoyBindings


class JoyDecoder:
    """Edge-detects buttons and returns the intents each new Joy sample fires."""

    def __init__(self, bindings: JoyBindings) -> None:
        self.bindings = bindings
        self._singles = [(button, intent) for intent, button in bindings.singles().items()]
        self._combos = [(frozenset(buttons), intent) for _, intent, buttons in bindings.combos()]
        self._held: frozenset[int] = frozenset()
        self.highest_button = max(
            [b for b, _ in self._singles] + [b for c, _ in self._combos for b in c]
        )

    def reset(self) -> None:
        """Forget held buttons (a new or reconnected pad)."""
        self._held = frozenset()

    def update(self, buttons: Sequence[int]) -> list[str]:
        """Intents fired by this sample, in binding order, each at most once."""
        held = frozenset(i for i, b in enumerate(buttons) if b)
        pressed = held - self._held
        self._held = held
        if not pressed:
            return []
        fired: list[str] = []
        in_combo: set[int] = set()
        for combo, intent in self._combos:
            if combo <= held:
                in_combo |= combo
                if combo & pressed and intent not in fired:
                    fired.append(intent)
        for button, intent in self._singles:
            if button in pressed and button not in in_combo and intent not in fired:
                fired.append(intent)
        return fired


def binding_problems(bindings: JoyBindings) -> list[tuple[str, str]]:
    """(parameter, message) for bindings outside the pad or that would fire two intents."""
    out: list[tuple[str, str]] = []
    n = bindings.button_count
    for param, button in (("damp_button", bindings.damp_button),
                          ("quit_button", bindings.quit_button)):
        if button >= n:
            out.append((param, f"button {button} is outside the pad's {n} buttons (0..{n - 1})"))
    if bindings.damp_button == bindings.quit_button:
        out.append(("quit_button", f"damp_button and quit_button are both {bindings.quit_button}"))
    seen: dict[frozenset[int], tuple[str, str]] = {}
    for param, intent, buttons in bindings.combos():
        for b in buttons:
            if b >= n:
                out.append((param, f"button {b} is outside the pad's {n} buttons (0..{n - 1})"))
        if buttons[0] == buttons[1]:
            out.append((param, f"a combo needs two different buttons, got {list(buttons)}"))
        key = frozenset(buttons)
        if key in seen and seen[key][1] != intent:
            out.append((param, f"same buttons as {seen[key][0]}: one press would fire both "
                               f"{seen[key][1]} and {intent}"))
        seen.setdefault(key, (param, intent))
    return out
