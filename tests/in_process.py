"""The real command line's ``main``, run in the test's own process.

A ``bar`` subprocess pays an interpreter start and bar's imports every time (pydantic,
numpy, MuJoCo, and onnx for a robot with a policy: ~1–2 s of CPU on the test machine, most
of it ``ml_dtypes``'s extension, which onnx imports). A test that checks what a command
prints and its exit status, not the process around it, runs :func:`bar_main` instead: the
same ``bar.cli.main.main`` the console script calls, with the same arguments, working
folder, output streams and exit status. Tests about the process itself (the console script,
signals, closed pipes, start-up imports, child processes) keep running a subprocess.

``tests/`` is on ``sys.path`` (pyproject's ``[tool.pytest.ini_options] pythonpath``).
"""

from __future__ import annotations

import contextlib
import io
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def bar_main(*args: str | Path, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    """``bar ARGS`` from ``cwd`` as the console script runs it, in this process.

    Returns what a ``subprocess.run(..., capture_output=True, text=True)`` would: the exit
    status (``main``'s return value, or an ``argparse`` usage error's ``SystemExit`` code, as
    the interpreter would turn it into one) and everything written to stdout and stderr.
    """
    from bar.cli.main import main

    words = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        try:
            code = main(words)
        except SystemExit as exc:  # argparse: --help exits 0, a usage error exits 2
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return subprocess.CompletedProcess(["bar", *words], code, out.getvalue(), err.getvalue())
