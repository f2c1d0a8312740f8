"""Two stacks on one machine never cross: each robot's keys carry its name, a taken port
is an error at start, and ``bar mode --robot NAME`` reaches that robot only.

Two whole bar_lite stacks on mock hardware, each ticking in its own thread (simulated
time) with its own Zenoh bridge on loopback, and ``bar mode`` (in-process) as the operator.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from bar.cli.main import main
from bar.hardware import MockHardware, MockHardwareSpec
from bar.runtime import ControlLoop, Stack, build_stack
from bar.transport.zenoh_bridge import TransportError, ZenohBridge
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[2]
REPORT = validate_path(ROOT / "configs/bar_lite.yaml")
assert REPORT.loaded is not None and REPORT.chart is not None, REPORT.problems
LOADED, CHART = REPORT.loaded, REPORT.chart


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@dataclass
class Running:
    """A stack whose loop ticks in a thread, with its bridge open."""

    stack: Stack
    bridge: ZenohBridge
    endpoint: str
    stop: threading.Event
    thread: threading.Thread


def start(namespace: str, endpoint: str, connect: list[str] | None = None) -> Running:
    robot = LOADED.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                      [j.effort_limit for j in robot.joints])
    stack = build_stack(LOADED, hardware=hw, chart=CHART)
    loop = ControlLoop(stack)
    spec = LOADED.config.transport.model_copy(update={"namespace": namespace,
                                                      "listen": [endpoint],
                                                      "connect": connect or []})
    bridge = ZenohBridge.for_stack(stack.bus, spec).open()
    stop = threading.Event()

    def run() -> None:
        loop.start()
        try:
            while not stop.is_set():
                loop.tick()
                stop.wait(0.0005)  # leave the interpreter to the Zenoh threads too
        finally:
            loop.stop()

    thread = threading.Thread(target=run, name=f"loop-{namespace}", daemon=True)
    thread.start()
    return Running(stack, bridge, endpoint, stop, thread)


@pytest.fixture
def two() -> Iterator[tuple[Running, Running]]:
    alpha = start("alpha", free_endpoint())
    # beta is connected to alpha: one Zenoh network, as two robots on a shared router are.
    beta = start("beta", free_endpoint(), connect=[alpha.endpoint])
    try:
        yield alpha, beta
    finally:
        for r in (alpha, beta):
            r.stop.set()
            r.thread.join(timeout=10)
            r.bridge.close()


def test_bar_mode_robot_reaches_that_robot_only(two: tuple[Running, Running],
                                                capsys: pytest.CaptureFixture[str]) -> None:
    alpha, beta = two
    # bar mode reaches the network through alpha, whose services would answer a query on
    # alpha's keys: only beta answers, and nothing happens to alpha.
    code = main(["mode", "damp", "--robot", "beta", "--connect", alpha.endpoint,
                 "--timeout", "10"])
    out, err = capsys.readouterr()
    assert code == 0, out + err
    assert "damp: zero_torque → damping" in out
    assert beta.stack.mode_manager.state == "damping"
    assert alpha.stack.mode_manager.state == "zero_torque"
    assert alpha.stack.mode_manager.transitions == []


def test_bar_mode_for_a_robot_that_is_not_there_gets_no_answer(
    two: tuple[Running, Running], capsys: pytest.CaptureFixture[str],
) -> None:
    alpha, beta = two
    code = main(["mode", "damp", "--robot", "gamma", "--connect", alpha.endpoint,
                 "--timeout", "1"])
    err = capsys.readouterr().err
    assert code == 1
    assert f"robot gamma at {alpha.endpoint} did not answer /bar/mode/damp" in err
    assert "bar/gamma/srv/" in err and "Traceback" not in err
    assert alpha.stack.mode_manager.state == beta.stack.mode_manager.state == "zero_torque"


def test_a_second_stack_on_a_taken_port_is_an_error_at_start(two: tuple[Running, Running]) -> None:
    alpha, _ = two
    spec = LOADED.config.transport.model_copy(update={"namespace": "gamma",
                                                      "listen": [alpha.endpoint]})
    from bar.transport import Bus

    with pytest.raises(TransportError, match=f"{alpha.endpoint} is already in use"):
        ZenohBridge.for_stack(Bus(), spec).open()


def test_bar_run_refuses_to_start_on_a_taken_port(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    endpoint = free_endpoint()
    (tmp_path / "statecharts").symlink_to(ROOT / "statecharts")  # the chart it refers to
    (tmp_path / "configs").mkdir()
    config = tmp_path / "configs" / "robot.yaml"
    config.write_text((ROOT / "configs/bar_lite_can.yaml").read_text()
                      + f"\ntransport:\n  listen: [{endpoint}]\n")
    from bar.transport import Bus

    with ZenohBridge(Bus(), listen=[endpoint]):  # another stack holds the port
        code = main(["run", str(config), "--duration", "0.2", "--no-realtime"])
    err = capsys.readouterr().err
    assert code == 1
    assert f"transport: {endpoint} is already in use" in err
    assert "--no-transport" in err and "Traceback" not in err
