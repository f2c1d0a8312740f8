"""``bar topic echo TOPIC``: print a running stack's messages on TOPIC, one JSON per line.

Only topics the stack sends to Zenoh can be echoed (the robot file's ``transport.publish``:
by default /lite/joint_states, /imu/data, /control_mode, /safety_status,
/standby_controller/state). Messages are printed in the JSON form bar's recordings use.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time
from typing import Any

from bar.cli.stack_args import add_stack_options, client_for
from bar.errors import BarError


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("topic", help="echo a topic of a running stack")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    echo = verbs.add_parser("echo", help="print each message on TOPIC as one JSON line")
    echo.add_argument("topic", help="e.g. /control_mode")
    add_stack_options(echo)
    echo.add_argument("--count", type=int, default=0, metavar="N",
                      help="stop after N messages (default: until Ctrl-C)")
    echo.set_defaults(run=run)


def as_json(message: Any) -> dict[str, Any]:
    """The message as recordings store it (or its fields, for types recordings skip)."""
    from bar.record.schemas import to_json

    try:
        return to_json(message)
    except TypeError:
        return {"type": type(message).__name__, "repr": repr(message)}


def run(args: argparse.Namespace) -> int:
    """Subscribe, print, stop at --count or Ctrl-C."""
    from bar.cli.mode import transport_of
    from bar.transport.codec import CodecError, decode
    from bar.transport.zenoh_bridge import topic_key

    if not args.topic.startswith("/"):
        raise BarError(f"{args.topic!r} is not a topic name; topics start with / "
                       "(e.g. /control_mode)")
    printed = 0
    done = threading.Event()
    lock = threading.Lock()

    def on_sample(sample: Any) -> None:
        nonlocal printed
        try:
            message = decode(sample.payload.to_bytes())
        except CodecError as exc:
            sys.stderr.write(f"bar topic: undecodable message on {args.topic}: {exc}\n")
            return
        with lock:
            if done.is_set():
                return
            print(json.dumps(as_json(message)), flush=True)
            printed += 1
            if args.count and printed >= args.count:
                done.set()

    with client_for(args) as client:
        subscriber = client.bridge.session.declare_subscriber(
            topic_key(client.prefix, args.topic), on_sample)
        start = time.monotonic()
        try:
            while not done.wait(0.1):
                if printed == 0 and time.monotonic() - start > args.timeout:
                    sent = transport_of(args.config).publish if not args.connect else []
                    hint = f"; the stack sends {', '.join(sent)}" if sent else ""
                    raise BarError(f"nothing on {args.topic} from {client.where} within "
                                   f"{args.timeout:g} s{hint} (transport.publish)")
        except KeyboardInterrupt:
            pass
        finally:
            subscriber.undeclare()
    return 0
