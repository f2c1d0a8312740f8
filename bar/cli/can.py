"""``bar can encode | decode | scan``: MIT-mode CAN bring-up tools.

* ``bar can encode --p P --v V --kp KP --kd KD --t T (--model NAME | --ranges ...)`` prints
  the command frame as 16 hex digits (each value defaults to 0; clamping and the
  special-frame rule are noted on stderr).
* ``bar can decode HEX (--model NAME | --ranges ... [--format F]) [--command]`` prints the
  fields of a reply (6 or 8 bytes), or of a command frame with ``--command``.
* ``bar can scan [CONFIG] [--interface I --channel C --bitrate B] [--ids 1-32]`` lists the
  ids that answer on a bus (each id is sent exit-motor-mode, which every MIT firmware
  answers without moving; a motor in motor mode goes limp). With a robot file, every bus
  of its motor table is scanned (simulated motors answer on ``interface: virtual``) and
  the answers are compared with the table.

``--ranges PMAX,VMAX,KPMAX,KDMAX,TMAX``: position, velocity and torque are ±max; kp and kd
go from 0 to max.
"""

from __future__ import annotations

import argparse
import re
import sys

import numpy as np

from bar.errors import BarError
from bar.hardware.mit import PRESETS, MitCanHardwareSpec, SimulatedMotors
from bar.hardware.mit.canbus import ScanHit, open_bus, scan
from bar.hardware.mit.codec import (
    DAMIAO_STATES,
    FORMAT_CODES,
    Ranges,
    ReplyFormat,
    cubemars_error_name,
    damiao_state_name,
    decode_commands,
    decode_replies,
    encode_commands,
    reply_counts,
    special_kind,
    unpack_command_counts,
)
from bar.hardware.mit.motors import MotorModel, known_models
from bar.validation import load_validated


class CanToolError(BarError):
    """A bring-up command that cannot do what it was asked."""


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register ``bar can`` and its subcommands."""
    p = sub.add_parser("can", help="MIT-mode CAN bring-up: encode, decode, scan")
    can_sub = p.add_subparsers(dest="can_command", required=True, metavar="SUBCOMMAND")

    enc = can_sub.add_parser("encode", help="print a command frame as 16 hex digits")
    for name, unit in (("p", "rad"), ("v", "rad/s"), ("kp", "N m/rad"), ("kd", "N m s/rad"),
                       ("t", "N m")):
        enc.add_argument(f"--{name}", type=float, default=0.0, help=f"{unit} (default 0)")
    _ranges_options(enc)
    enc.set_defaults(run=run_encode)

    dec = can_sub.add_parser("decode", help="print the fields of a reply (or a command)")
    dec.add_argument("hex", help="the frame's bytes, e.g. 017FFF7FF7FF or '01 7F FF ...'")
    _ranges_options(dec)
    dec.add_argument("--format", choices=[f.value for f in ReplyFormat],
                     help="reply form (default: the model's; needed for 8 bytes with --ranges)")
    dec.add_argument("--command", dest="as_command", action="store_true",
                     help="decode a command frame")
    dec.set_defaults(run=run_decode)

    sc = can_sub.add_parser("scan", help="list the ids that answer on a bus")
    sc.add_argument("config", nargs="?", help="robot file: scan its buses, compare its table")
    sc.add_argument("--interface", default="socketcan", help="python-can interface")
    sc.add_argument("--channel", help="python-can channel, e.g. can0 (without CONFIG)")
    sc.add_argument("--bitrate", type=int, default=1_000_000, help="bit/s (default 1000000)")
    sc.add_argument("--ids", default="1-32", help="ids to ask: 1-32, 0x01-0x7F, 1,2,5 ...")
    sc.add_argument("--timeout-ms", type=float, default=20.0, help="wait per id (default 20)")
    sc.set_defaults(run=run_scan)


def _ranges_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--model", help=f"motor model: {', '.join(known_models())}")
    g.add_argument("--ranges", metavar="PMAX,VMAX,KPMAX,KDMAX,TMAX",
                   help="explicit ranges (P, V, T symmetric; KP and KD from 0)")


def _model(args: argparse.Namespace) -> tuple[Ranges, MotorModel | None]:
    if args.model:
        model = PRESETS.get(args.model)
        if model is None:
            raise CanToolError(f"unknown motor model {args.model!r}; known: "
                               f"{', '.join(known_models())}")
        return Ranges.symmetric(model.position_max, model.velocity_max, model.kp_max,
                                model.kd_max, model.torque_max), model
    parts = args.ranges.split(",")
    try:
        values = [float(x) for x in parts]
    except ValueError:
        values = []
    if len(values) != 5 or not all(np.isfinite(v) and v > 0 for v in values):
        raise CanToolError(f"--ranges wants five positive numbers PMAX,VMAX,KPMAX,KDMAX,TMAX, "
                           f"got {args.ranges!r}")
    p_max, v_max, kp_max, kd_max, t_max = values
    return Ranges.symmetric(p_max, v_max, kp_max, kd_max, t_max), None


def run_encode(args: argparse.Namespace) -> int:
    """Print the command frame."""
    r, _ = _model(args)
    values = {f: np.array([getattr(args, f)], dtype=np.float64) for f in ("p", "v", "kp", "kd",
                                                                          "t")}
    for f, v in values.items():
        lo, hi = float(getattr(r, f"{f}_min")[0]), float(getattr(r, f"{f}_max")[0])
        if not np.isfinite(v[0]):
            raise CanToolError(f"--{f} must be a number, got {v[0]}")
        if not lo <= v[0] <= hi:
            print(f"note: {f} {v[0]:g} is outside [{lo:g}, {hi:g}] and is clamped",
                  file=sys.stderr)
    frames, moved = encode_commands(values["p"], values["v"], values["kp"], values["kd"],
                                    values["t"], r)
    if moved:
        print("note: this command encodes to a special frame; position moved down one count "
              "so that it is not one", file=sys.stderr)
    print(frames[0].tobytes().hex().upper())
    return 0


def _parse_hex(text: str) -> bytes:
    cleaned = re.sub(r"0x|[\s:,_-]", "", text, flags=re.IGNORECASE)
    try:
        data = bytes.fromhex(cleaned)
    except ValueError:
        raise CanToolError(f"{text!r} is not hex bytes") from None
    return data


def run_decode(args: argparse.Namespace) -> int:
    """Print the fields of a frame."""
    r, model = _model(args)
    data = _parse_hex(args.hex)
    if args.as_command:
        return _decode_command(data, r)
    if len(data) not in (6, 8):
        raise CanToolError(f"a reply is 6 or 8 bytes (12 or 16 hex digits), got {len(data)}")
    fmt = ReplyFormat(args.format) if args.format else None
    if fmt is None and model is not None:
        fmt = model.reply_format
    if fmt is None:
        if len(data) == 8:
            raise CanToolError("8-byte replies differ between firmwares: give --format damiao "
                               "or --format cubemars (or --model)")
        fmt = ReplyFormat.MIT6
    rows = np.zeros((1, 8), dtype=np.uint8)
    rows[0, :len(data)] = np.frombuffer(data, dtype=np.uint8)
    rep = decode_replies(rows, np.array([len(data)]), np.array([FORMAT_CODES[fmt]], np.int8), r)
    p_c, v_c, t_c = (int(c[0]) for c in reply_counts(rows))
    shown = fmt.value if len(data) == 8 else "6-byte"
    print(f"reply ({shown}, {len(data)} bytes): {data.hex(' ').upper()}")
    b0 = data[0]
    if fmt is ReplyFormat.DAMIAO and len(data) == 8:
        print(f"  id           0x{b0 & 0xF:X} (low nibble of the motor id)")
        print(f"  state        0x{b0 >> 4:X} {damiao_state_name(b0 >> 4)}")
    else:
        print(f"  id           0x{b0:02X}")
    print(f"  position     {float(rep.p[0]):+.4f} rad     (count {p_c})")
    print(f"  velocity     {float(rep.v[0]):+.3f} rad/s   (count {v_c})")
    print(f"  torque       {float(rep.t[0]):+.3f} N m     (count {t_c})")
    if len(data) == 8 and fmt is ReplyFormat.DAMIAO:
        print(f"  MOS temp     {data[6]} °C")
        print(f"  rotor temp   {data[7]} °C")
    elif len(data) == 8 and fmt is ReplyFormat.CUBEMARS:
        print(f"  temperature  {float(rep.temperature[0]):.0f} °C")
        print(f"  error        {data[7]} {cubemars_error_name(data[7])}")
    return 0


def _decode_command(data: bytes, r: Ranges) -> int:
    if len(data) != 8:
        raise CanToolError(f"a command frame is 8 bytes (16 hex digits), got {len(data)}")
    kind = special_kind(data)
    print(f"command: {data.hex(' ').upper()}")
    if kind is not None:
        print(f"  special frame: {kind.name.lower().replace('_', ' ')}")
        return 0
    rows = np.frombuffer(data, dtype=np.uint8).reshape(1, 8)
    c = decode_commands(rows, r)
    counts = unpack_command_counts(rows)
    for label, f, unit in (("position", "p", "rad"), ("velocity", "v", "rad/s"),
                           ("kp", "kp", "N m/rad"), ("kd", "kd", "N m s/rad"),
                           ("torque", "t", "N m")):
        print(f"  {label:<12} {float(getattr(c, f)[0]):+.4f} {unit:<10}"
              f"(count {int(getattr(counts, f)[0])})")
    return 0


def parse_ids(text: str) -> list[int]:
    """``1-32``, ``0x01-0x7F``, ``1,2,5`` → ids; every one in 1..0x7FF."""
    ids: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if not part:
                continue
            lo, sep, hi = part.partition("-")
            a = int(lo, 0)
            b = int(hi, 0) if sep else a
            ids += range(a, b + 1)
    except ValueError:
        raise CanToolError(
            f"--ids {text!r}: write ranges and lists like 1-32 or 1,2,0x10") from None
    bad = [i for i in ids if not 1 <= i <= 0x7FF]
    if bad or not ids:
        raise CanToolError(f"--ids {text!r}: ids are 1..0x7FF (standard CAN ids)")
    return ids


def describe_hit(hit: ScanHit) -> str:
    """One answer in words, with a guess at its form."""
    data = hit.data
    line = (f"id 0x{hit.can_id:02X} answered on 0x{hit.reply_id:02X}: "
            f"{data.hex(' ').upper()}")
    if len(data) == 6:
        return line + "  (6-byte form: Mini Cheetah firmware or early CubeMars)"
    if len(data) != 8:
        return line + "  (unrecognized length)"
    state = data[0] >> 4
    damiao = (data[0] & 0xF) == (hit.can_id & 0xF) and state in DAMIAO_STATES
    cubemars = data[0] == (hit.can_id & 0xFF)
    dm_text = f"Damiao form: state {damiao_state_name(state)}"
    cm_text = f"CubeMars form: {data[6]} °C, {cubemars_error_name(data[7])}"
    if damiao and cubemars:  # state 0 and an id below 16: byte 0 cannot tell them apart
        return line + (f"  ({cm_text})" if hit.reply_id == 0 else f"  ({dm_text})")
    if damiao:
        return line + f"  ({dm_text})"
    if cubemars:
        return line + f"  ({cm_text})"
    return line + "  (unrecognized form)"


def run_scan(args: argparse.Namespace) -> int:
    """Ask every id; 0 if something answered (and, with CONFIG, every motor of the table)."""
    ids = parse_ids(args.ids)
    timeout = args.timeout_ms / 1000.0
    if args.config is None:
        if not args.channel:
            raise CanToolError("give --channel (e.g. can0), or a robot file to scan its buses")
        bus = open_bus(args.interface, args.channel, args.bitrate, {})
        try:
            hits = scan(bus, ids, timeout)
        finally:
            bus.shutdown()
        print(f"{args.channel} ({args.interface}, {args.bitrate:,} bit/s): "
              f"{len(hits)} of {len(ids)} ids answered")
        for hit in hits:
            print("  " + describe_hit(hit))
        return 0 if hits else 1
    return _scan_config(args.config, ids, timeout)


def _scan_config(path: str, ids: list[int], timeout: float) -> int:
    report = load_validated(path)
    spec = report.loaded.config.hardware
    if not isinstance(spec, MitCanHardwareSpec):
        raise CanToolError(f"{path} has hardware type {spec.type}; bar can scan needs mit_can")
    motors, _ = spec.resolve(report.loaded.robot.joint_limits())
    wanted = sorted(set(ids) | {m.can_id for m in motors})
    all_ok = True
    for name in spec.buses():
        interface, bitrate, options = spec.bus_settings(name)
        channel = name
        sim = None
        if spec.simulated(name):
            channel = f"bar-scan-{name}"
            sim = SimulatedMotors(motors, {name: channel}, spec.simulation)
            sim.start()
        try:
            bus = open_bus(interface, channel, bitrate, options)
            try:
                hits = scan(bus, wanted, timeout)
            finally:
                bus.shutdown()
        finally:
            if sim is not None:
                sim.stop()
        mine = {m.can_id: m for m in motors if m.bus == name}
        answered = {h.can_id for h in hits}
        shown = f"{name} ({interface}{', simulated motors' if sim else ''}, {bitrate:,} bit/s)"
        print(f"{shown}: {len(hits)} ids answered")
        for hit in hits:
            m = mine.get(hit.can_id)
            tag = f"  [{m.joint}, {m.model.name}]" if m else "  [not in the motor table]"
            reply_ok = m is None or hit.reply_id == m.reply_id
            note = "" if m is None or reply_ok else (
                f" (table expects replies on 0x{m.reply_id:02X})")
            print("  " + describe_hit(hit) + tag + note)
            all_ok &= reply_ok
        for can_id, m in sorted(mine.items()):
            if can_id not in answered:
                print(f"  id 0x{can_id:02X} [{m.joint}, {m.model.name}]: no answer")
                all_ok = False
    return 0 if all_ok else 1

