"""``hardware.simulation``: what the simulated firmware behind ``interface: virtual`` is like.

Apart from :mod:`~bar.hardware.mit.sim_motors` so that reading a robot file does not import
python-can and the firmware simulation.
"""

from __future__ import annotations

from pydantic import Field

from bar.spec import StrictSpec


class SimulationSpec(StrictSpec):
    """``hardware.simulation``: the simulated motors behind ``interface: virtual``."""

    inertia: float = Field(default=0.05, ge=1e-6, le=100,
                           description="Load inertia per motor, kg m², [1e-6, 100].")
    friction: float = Field(default=0.1, ge=0, le=1000,
                            description="Viscous friction, N m s/rad, [0, 1000].")
    coulomb_friction: float = Field(
        default=0.2, ge=0, le=1000,
        description="Dry friction, N m, [0, 1000]: holds a joint still against small torques "
        "(e.g. the half count a zero-torque command decodes to, 0.05 N m on ±200 N m).",
    )
    substep_s: float = Field(default=0.001, ge=1e-6, le=0.01,
                             description="Largest integration step, s, [1e-6, 0.01].")
    ambient_temperature_c: float = Field(
        default=30.0, ge=-50, le=150, description="Temperature at start, °C, [-50, 150]."
    )
    can_timeout_ms: float | None = Field(
        default=None, gt=0, le=10_000,
        description="The firmware's CAN watchdog, ms, (0, 10000] (off by default, as "
        "shipped): a motor in motor mode that hears nothing for this long goes limp "
        "(Damiao: state D, communication lost, and out of motor mode; the others: zero command).",
    )
    process: bool = Field(
        default=True,
        description="Run each bus's simulated firmware in its own process, talking to the "
        "driver over a socket pair (the code path of a real bus; what bar run uses). False: "
        "threads in the driver's process on python-can's virtual bus (unit tests).",
    )
    silent_joints: list[str] = Field(
        default_factory=list,
        description="Joints whose simulated motor never answers (rehearse a dead motor).",
    )
    trip_temperature_c: float = Field(
        default=100.0, gt=0, le=300,
        description="The firmware's own over-temperature protection, °C, (0, 300] (Damiao state C, "
        "CubeMars error 1; the motor leaves motor mode).",
    )
