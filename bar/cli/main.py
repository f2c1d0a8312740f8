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
                   "policy", "mode",
                   # introspection of a running stack (docs/ros2.md)
                   "status", "controllers", "hardware_cmd", "topic")
EXIT_STDOUT_CLOSED = 141
"""128 + SIGPIPE: what the shell shows for a tool whose reader went away."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand (this imports them: the heavy part)."""
    import importlib

    parser = argparse.ArgumentParser(
        prog="bar", description="Statechart-driven controllers for MIT-mode humanoids."
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"bar.cli.{name}").add_parser(sub)
    return parser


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
            parser = build_parser()
            args = parser.parse_args(argv)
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
