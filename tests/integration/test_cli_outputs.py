"""Output that cannot be written never stops a run; output files are checked and reported."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from in_process import bar_main
from stop_helpers import BAR, CAN, ENV, ROOT, read_until

from bar.cli.console import Console

SESSION = "0.3:damp,0.6:load,2.5:quit"
SIM = ["sim", "--runner", "none", "--script", "0.3:damp,0.6:load,1.5:damp,2.0:quit"]


def test_bar_run_under_a_closed_stdout_runs_the_session_to_its_end() -> None:
    # bar run | head -1: the reader goes away after the first line
    proc = subprocess.Popen([*BAR, "run", str(CAN), "--no-realtime", "--no-transport",
                             "--script", SESSION], cwd=ROOT, env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    read_until(proc.stdout, "bar run:")
    proc.stdout.close()
    err = proc.stderr.read()
    proc.wait(timeout=60)
    assert proc.returncode == 0, err  # quit was reached: the loop ran the whole script
    assert "bar run: stdout:" in err and "(Broken pipe)" in err
    assert "Traceback" not in err


def test_bar_run_with_stdout_and_stderr_on_dev_full_still_runs_to_quit() -> None:
    with open("/dev/full", "w") as full:
        r = subprocess.run([*BAR, "-v", "run", str(CAN), "--no-realtime", "--no-transport",
                            "--script", SESSION], cwd=ROOT, env=ENV, stdout=full,
                           stderr=full, timeout=60)
    assert r.returncode == 0  # logging and printing failed all along; the robot did not care


def test_bar_validate_into_a_closed_pipe_exits_quietly_with_141() -> None:
    proc = subprocess.Popen([*BAR, "validate", "configs/bar_lite.yaml", "configs/bar_lite.yaml"],
                            cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert err == ""


def test_a_console_never_blocks_on_a_pipe_nobody_reads() -> None:
    read, write = os.pipe()
    console = Console(write, capacity=100)
    try:
        for i in range(5000):  # far more than the pipe holds and than the capacity
            console.say(f"line {i} " + "x" * 4000)
        assert console.lost > 0  # dropped and counted, not waited for
        assert not console.close(timeout=0.2)  # the writer is still stuck on the full pipe
        assert "lines not written (the stream was too slow)" in console.trouble("out")
    finally:
        os.close(read)  # the stuck write now fails with EPIPE and the thread ends
        os.close(write)


def test_bar_sim_outputs_on_dev_full_are_errors_after_a_clean_run() -> None:
    r = subprocess.run([*BAR, *SIM, "--quiet", "--record", "/dev/full", "--summary",
                        "/dev/full", "--plot", "/dev/full"], cwd=ROOT, env=ENV,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "final state: finished" in r.stdout  # the loop ran to its end first
    assert ("bar sim: error: cannot write the recording /dev/full: No space left on device"
            in r.stderr)
    assert "bar sim: error: cannot write the summary /dev/full: No space left on device" in r.stderr
    assert "bar sim: error: no plot /dev/full: the recording it is drawn from failed" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("option", ["--record", "--plot", "--summary"])
def test_bar_sim_refuses_a_read_only_folder_before_the_run(option: str) -> None:
    folder = Path(tempfile.mkdtemp(prefix="bar-read-only-"))
    try:
        folder.chmod(0o555)
        # root may write into a 0555 folder; sysfs refuses everyone a new file
        target = Path("/sys/fs/bar-test") if os.geteuid() == 0 else folder / "out"
        r = bar_main(*SIM, option, str(target / "file"))  # a usage error: no process needed
        assert r.returncode == 2, r.stdout + r.stderr
        what = {"--record": "recording", "--plot": "plot", "--summary": "summary"}[option]
        assert f"bar sim: error: cannot write the {what} {target / 'file'}: cannot create" \
            in r.stderr
        assert "transitions:" not in r.stdout  # nothing ran
    finally:
        folder.chmod(0o755)
        shutil.rmtree(folder)
