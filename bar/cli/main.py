"""The ``bar`` command. No traceback reaches the user: errors are printed plainly.

Exit status (docs/cli.md): 0 ok, 1 a problem found (or an error), 2 bad usage, 3 a bug in
bar, 128 + N on signal N (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP), 141 when stdout was closed
under a command that only prints. The signal handlers are installed here, before any
heavy import (:mod:`bar.cli.stops`), so those codes hold from the first instant.
"""

from __future__ import annotations

import os
import sys

from bar.cli.stops import STOPS, SignalExit, die_with_parent, exit_code, signal_name

# ``python -m bar.cli.main`` or the ``bar`` console script: this process is the command.
# Imported by a test or another program, the handlers are only set while main() runs.
_PROGRAM = __name__ == "__main__" or os.path.basename(sys.argv[0] or "") == "bar"
if _PROGRAM:
    STOPS.install()
    die_with_parent()

import argparse  # noqa: E402 — after the handlers, on purpose
import contextlib  # noqa: E402
import errno  # noqa: E402
import logging  # noqa: E402
import signal  # noqa: E402
from typing import Any  # noqa: E402

COMMAND_MODULES = ("validate", "diagram", "sim", "plot", "init", "run", "can", "joy", "demo",
                   "policy", "mode", "status", "controllers", "hardware", "topic")
COMMAND_HELP = {
    "validate": "check robot files (or ROS 2 controller files)",
    "diagram": "draw the statechart (mermaid, dot, svg) or export it as SCXML",
    "sim": "run the whole stack on the simulated robot",
    "plot": "plot a recording made with bar sim --record",
    "init": "write a starting robot file for an MJCF (or URDF) model",
    "run": "run the stack on the robot, on the wall clock",
    "can": "MIT-mode CAN bring-up: encode, decode, scan",
    "joy": "print live gamepad button and axis indices",
    "demo": "run the operator's session on mock hardware",
    "policy": "inspect, attach metadata to, or run an ONNX policy",
    "mode": "send DAMP, LOAD, START_* or QUIT to a running stack",
    # introspection of a running stack (docs/ros2.md)
    "status": "mode, controllers, rates and faults of a running stack",
    "controllers": "list or switch the controllers of a running stack",
    "hardware": "the hardware interfaces of a running stack",
    "topic": "echo a topic of a running stack",
}
"""Each command's one-line help, so that ``bar --help`` lists the commands without importing
them (a test checks these match the modules' own). A command missing here is imported."""
EXIT_STDOUT_CLOSED = 141
"""128 + SIGPIPE: what the shell shows for a tool whose reader went away."""
_GLOBAL_FLAGS = ("-v", "--verbose")


def command_of(argv: list[str]) -> str | None:
    """The command word in ``argv`` (the first word that is not a global flag), or None.

    None also when help or the version is asked for before any command: then no command
    module is needed at all.
    """
    for word in argv:
        if word in _GLOBAL_FLAGS:
            continue
        if word.startswith("-"):
            return None
        return word
    return None


def build_parser(only: str | None = None, *, every: bool = True) -> argparse.ArgumentParser:
    """The argument parser.

    With ``every`` (the default) each subcommand's module is imported and adds its parser.
    Otherwise only the module of ``only`` is (start-up: ``bar validate`` must not pay for
    MuJoCo, onnxruntime or Zenoh, ``bar --help`` for anything): the other commands get a
    placeholder with their help line, so that ``bar --help`` and a misspelt command read as
    before. ``-v`` is accepted after the command too.
    """
    import importlib

    from bar.version import __version__

    parser = argparse.ArgumentParser(
        prog="bar", description="Statechart-driven controllers for MIT-mode humanoids.",
        allow_abbrev=False,  # `bar can encode --v 1.0` is the velocity, not --verbose/--version
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log more")
    parser.add_argument("--version", action="version", version=f"bar {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        if every or name == only or name not in COMMAND_HELP:
            importlib.import_module(f"bar.cli.{name}").add_parser(sub)
            # SUPPRESS: without -v after the command, the top-level value stands.
            sub.choices[name].add_argument("-v", "--verbose", action="store_true",
                                           default=argparse.SUPPRESS, help="log more")
        else:
            sub.add_parser(name, help=COMMAND_HELP[name], add_help=False)
    return parser


def parse(argv: list[str] | None) -> argparse.Namespace:
    """Parse ``argv`` (default ``sys.argv[1:]``), importing only the command it names."""
    words = sys.argv[1:] if argv is None else list(argv)
    name = command_of(words)
    known = name in COMMAND_MODULES
    return build_parser(name if known else None, every=False).parse_args(words)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush cannot fail again."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _say_error(text: str) -> None:
    with contextlib.suppress(OSError, ValueError):  # stderr is gone too: the status says it
        print(text, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script."""
    previous: dict[int, Any] = {}
    if not _PROGRAM:
        previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM,
                                                     signal.SIGHUP)}
        STOPS.install()
    STOPS.reset()
    STOPS.early = False
    command = "bar"
    try:
        try:
            args = parse(argv)
            command = f"bar {args.command}"
            logging.raiseExceptions = False  # a failing log stream is not a control failure
            logging.basicConfig(
                level=logging.INFO if args.verbose else logging.WARNING,
                format="%(levelname)s %(name)s: %(message)s",
            )
            code = int(args.run(args))
            sys.stdout.flush()
            return code
        except KeyboardInterrupt:
            _say_error(f"{command}: interrupted")
            return exit_code(signal.SIGINT)
        except SignalExit as exc:
            word = "interrupted" if exc.signum == signal.SIGINT else "stopped by"
            _say_error(f"{command}: {word}" + ("" if exc.signum == signal.SIGINT
                                               else f" {signal_name(exc.signum)}"))
            return exit_code(exc.signum)
    except (KeyboardInterrupt, SignalExit) as exc:  # a second signal while saying so
        return exit_code(signal.SIGINT if isinstance(exc, KeyboardInterrupt) else exc.signum)
    except OSError as exc:
        if exc.errno == errno.EPIPE:  # the reader went away (bar validate | head)
            _silence_stdout()
            return EXIT_STDOUT_CLOSED
        if exc.errno == errno.ENOSPC:
            _silence_stdout()
            _say_error(f"{command}: error: cannot write the output: {exc.strerror}")
            return 1
        return _internal_error(command, exc)
    except Exception as exc:
        from bar.errors import BarError

        signum = _signal_in_chain(exc)
        if signum is not None:  # Python wrapped it (an error in __set_name__, say)
            _say_error(f"{command}: stopped by {signal_name(signum)}")
            return exit_code(signum)
        if isinstance(exc, BarError):
            from bar.cli.outputs import UsageError

            _say_error(f"{command}: error: {exc}")
            return 2 if isinstance(exc, UsageError) else 1
        return _internal_error(command, exc)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _signal_in_chain(exc: BaseException) -> int | None:
    """The signal behind ``exc``, when a signal's exception is its cause or context."""
    seen: set[int] = set()
    link: BaseException | None = exc
    while link is not None and id(link) not in seen:
        seen.add(id(link))
        if isinstance(link, SignalExit):
            return link.signum
        if isinstance(link, KeyboardInterrupt):
            return int(signal.SIGINT)
        link = link.__cause__ or link.__context__
    return None


def _internal_error(command: str, exc: Exception) -> int:
    """A bug in bar: say so without a traceback unless asked."""
    if os.environ.get("BAR_DEBUG"):
        raise exc
    _say_error(f"{command}: internal error: {type(exc).__name__}: {exc} "
               "(set BAR_DEBUG=1 for a traceback)")
    return 3


if __name__ == "__main__":
    sys.exit(main())
