"""Start-up of the ``bar`` command: each command imports only what it uses.

Checked in a fresh interpreter (a subprocess) by looking at ``sys.modules`` after the
command ran: never by timing.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from bar import __version__
from bar.cli.main import COMMAND_HELP, COMMAND_MODULES, build_parser, command_of, main

ROOT = Path(__file__).resolve().parents[3]
HEAVY = ("mujoco", "onnxruntime", "zenoh", "matplotlib")

_PROBE = """
import json, sys
from bar.cli.main import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print(json.dumps({"code": code, "modules": sorted(sys.modules)}), file=sys.stderr)
"""


def imported_by(*argv: str) -> tuple[int, set[str]]:
    """The exit status of ``bar ARGV`` run in a fresh interpreter, and what it imported."""
    done = subprocess.run([sys.executable, "-c", _PROBE, *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    report = json.loads(done.stderr.strip().splitlines()[-1])
    return int(report["code"] or 0), {m.split(".")[0] for m in report["modules"]}


def test_bar_help_imports_no_heavy_library_and_not_numpy() -> None:
    code, modules = imported_by("--help")
    assert code == 0
    assert not modules & {*HEAVY, "numpy", "pydantic"}, modules & {*HEAVY, "numpy", "pydantic"}


def test_bar_validate_imports_neither_onnx_onnxruntime_zenoh_nor_matplotlib() -> None:
    # mujoco is imported here because validating a MuJoCo robot compiles its model; the
    # robot files of other hardware do not import it (below). bar_lite's policy is checked
    # (metadata, inputs, outputs) without the onnx package (bar/policy/onnx_wire.py).
    code, modules = imported_by("validate", "configs/bar_lite.yaml")
    assert code == 0
    assert not modules & {"onnx", "onnxruntime", "zenoh", "matplotlib"}


def test_bar_validate_of_a_can_robot_does_not_import_mujoco() -> None:
    code, modules = imported_by("validate", "configs/bar_lite_can.yaml")
    assert code == 0
    assert not modules & {"mujoco", "onnxruntime", "zenoh", "matplotlib"}


def test_bar_diagram_imports_no_simulator_policy_engine_transport_or_plotting() -> None:
    code, modules = imported_by("diagram", "configs/bar_lite.yaml")
    assert code == 0
    assert not modules & {"mujoco", "onnxruntime", "zenoh", "matplotlib"}


def test_every_command_help_line_is_the_one_its_module_registers() -> None:
    full = build_parser()
    sub = next(a for a in full._actions if isinstance(a, argparse._SubParsersAction))
    registered = {c.dest: c.help for c in sub._choices_actions}
    assert set(COMMAND_MODULES) <= set(registered)
    for name, line in COMMAND_HELP.items():
        assert registered[name] == line, name


def test_version_prints_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"bar {__version__}"


@pytest.mark.parametrize("argv", [["-v", "validate", "X"], ["validate", "X", "-v"],
                                  ["validate", "-v", "X"], ["validate", "X", "--verbose"]])
def test_verbose_is_accepted_before_or_after_the_command(argv: list[str]) -> None:
    args = build_parser("validate", every=False).parse_args(argv)
    assert args.verbose is True
    assert args.command == "validate"


def test_without_verbose_anywhere_it_is_off() -> None:
    args = build_parser("validate", every=False).parse_args(["validate", "X"])
    assert args.verbose is False


def test_command_word_skips_global_flags_and_stops_at_help() -> None:
    assert command_of(["-v", "sim", "--seconds", "1"]) == "sim"
    assert command_of(["--help", "sim"]) is None
    assert command_of([]) is None


def test_a_misspelt_command_is_a_usage_error_naming_the_choices(
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["valdate"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'valdate'" in err and "'validate'" in err
