"""``bar joy [DEV]``: live button and axis indices of a gamepad, to remap the bindings.

Prints one line whenever the pad's state changes: the Joy indices of the buttons held
(with the evdev codes they come from) and every axis value, in the Xbox layout the
``mode_manager.joy.*`` bindings use (see :mod:`bar.input.gamepad`). Keys and axes the
layout does not map are printed with their raw evdev codes, so that another pad can be
mapped by hand. ``--list`` lists the gamepads found. Ctrl-C ends it. Needs evdev
(``pip install 'bar[gamepad]'``).
"""

from __future__ import annotations

import argparse
import select

from bar.input.gamepad import (
    CODE_NAMES,
    EV_ABS,
    EV_KEY,
    XBOX_AXES,
    XBOX_BUTTONS,
    JoyState,
    find_gamepads,
    open_evdev,
)


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("joy", help="print live gamepad button and axis indices")
    p.add_argument("device", nargs="?", default="auto",
                   help="/dev/input/eventN (default: the first gamepad found)")
    p.add_argument("--list", action="store_true", help="list the gamepads found and exit")
    p.set_defaults(run=run)


def state_line(state: JoyState) -> str:
    """``buttons: 4 (BTN_TL) 0 (BTN_SOUTH/A) | axes: 0 +0.00 1 -0.52 ...``."""
    code_of = {index: code for code, index in state.button_map.items()}
    held = [f"{i} ({CODE_NAMES.get(code_of.get(i, -1), '?')})"
            for i, b in enumerate(state.buttons) if b]
    axes = " ".join(f"{i} {a:+.2f}" for i, a in enumerate(state.axes))
    return f"buttons: {' '.join(held) if held else '-'} | axes: {axes}"


def run(args: argparse.Namespace) -> int:
    """List pads, or print the live state until Ctrl-C."""
    if args.list:
        pads = find_gamepads()
        for path, name in pads:
            print(f"{path}  {name}")
        if not pads:
            print("no gamepad found")
        return 0 if pads else 1
    dev = open_evdev(args.device)
    print(f"{dev.name} ({dev.path}); press buttons, move sticks; Ctrl-C to stop")
    state = JoyState(dev.axes)
    print(state_line(state))
    try:
        while True:
            ready, _, _ = select.select([dev.fileno()], [], [], 0.5)
            if not ready:
                continue
            changed = False
            for type_, code, value in dev.events():
                if type_ == EV_KEY and code not in XBOX_BUTTONS:
                    print(f"unmapped key: evdev code {code} (0x{code:X}) value {value}")
                elif type_ == EV_ABS and code not in XBOX_AXES:
                    print(f"unmapped axis: evdev code {code} (0x{code:X}) value {value}")
                changed |= state.apply(type_, code, value)
            if changed:
                print(state_line(state))
    except KeyboardInterrupt:
        return 0
    except OSError as exc:
        print(f"{dev.name}: lost ({exc})")
        return 1
    finally:
        dev.close()
