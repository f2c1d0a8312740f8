"""What ``bar status``, ``bar controllers list`` and ``bar hardware interfaces`` show.

Each function reads the stack and returns plain JSON-ready data. They run in the control
thread (the server hands them over between two ticks), so what they see is one consistent
instant: never half a controller switch.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from bar.control.interfaces import COMMAND_INTERFACES, STATE_INTERFACES

if TYPE_CHECKING:
    from bar.runtime.loop import ControlLoop


class Uptime:
    """Wall time and ticks since the server started, for the measured loop rate."""

    def __init__(self, loop: ControlLoop) -> None:
        self.wall0 = time.monotonic()
        self.ticks0 = loop.ticks
        self.sim0 = loop.stack.clock.now()


def status(loop: ControlLoop, uptime: Uptime) -> dict[str, Any]:
    """Mode, active controllers, rates, faults, uptime."""
    stack = loop.stack
    mm = stack.mode_manager
    active = stack.manager.active_controllers()
    wall = max(time.monotonic() - uptime.wall0, 1e-9)
    now = stack.clock.now()
    safety = stack.safety.status
    return {
        "robot": stack.loaded.robot.name,
        "mode": mm.state,
        "controller": next((c for c in active if stack.manager.holds_commands(c)), ""),
        "active_controllers": active,
        "time_in_mode_s": round(mm.control_mode(now).time_in_state, 6),
        "rates": {
            "update_rate_hz": stack.update_rate,
            "measured_hz": round((loop.ticks - uptime.ticks0) / wall, 3),
            "mode_manager_hz": mm.params.tick_rate_hz,
            "real_time_factor": round((now - uptime.sim0) / wall, 3),
        },
        "safety_ok": bool(safety.ok),
        "faults": [str(f) for f in safety.faults],
        "safety_message": safety.message,
        "fault_count": stack.safety.fault_count,
        "fallbacks": len(loop.fallbacks),
        "mode_manager_failure": loop.mode_manager_failure,
        "last_refusal": ({"intent": mm.last_refused_intent, "reason": mm.last_refusal_reason}
                         if mm.last_refused_intent else None),
        "uptime_s": round(wall, 3),
        "stack_time_s": round(now, 6),
        "ticks": loop.ticks,
    }


def controllers(loop: ControlLoop) -> list[dict[str, Any]]:
    """``ros2 control list_controllers``'s rows, with bar's fallbacks."""
    return [{
        "name": c.name,
        "type": c.type,
        "state": str(c.state.value),
        "update_rate": c.update_rate,
        "claimed_interfaces": list(c.claimed_interfaces),
        "required_command_interfaces": list(c.required_command_interfaces),
        "required_state_interfaces": list(c.required_state_interfaces),
        "fallback_controllers": list(c.fallback_controllers),
    } for c in loop.stack.manager.list_controllers()]


def hardware_interfaces(loop: ControlLoop) -> dict[str, Any]:
    """``ros2 control list_hardware_interfaces``: every interface, who claims a command one."""
    stack = loop.stack
    claimed: dict[str, str] = {}
    for c in stack.manager.list_controllers():
        for name in c.claimed_interfaces:
            claimed[name] = c.name
    joints = list(stack.hardware.joint_names)
    return {
        "hardware": stack.loaded.config.hardware.type,
        "command_interfaces": [
            {"name": f"{j}/{i}", "available": True, "claimed": f"{j}/{i}" in claimed,
             "claimed_by": claimed.get(f"{j}/{i}", "")}
            for j in joints for i in COMMAND_INTERFACES],
        "state_interfaces": [{"name": f"{j}/{i}", "available": True}
                             for j in joints for i in STATE_INTERFACES],
    }
