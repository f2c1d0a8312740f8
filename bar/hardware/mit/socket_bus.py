"""A CAN bus between two processes: a python-can bus on a Unix seqpacket socket pair.

The simulated firmware runs in its own process and must talk to the driver through a
real inter-process transport, so that the driver's code path is the one a SocketCAN bus
takes: ``bus.send(msg)`` writes one frame to a kernel socket, ``bus.recv(timeout)``
waits on the socket's file descriptor (``fileno``, as SocketCAN's does) and reads one.

Why not one of python-can's own interfaces: ``socketcan`` on ``vcan`` needs the vcan
kernel module (not loadable here), ``udp_multicast`` joins its group on the default
interface (the machine's Ethernet, not loopback, unless the routing table is changed)
and needs msgpack, and ``socketcand`` needs a socketcand daemon, which itself runs on
SocketCAN, and has no ``fileno``. A ``socketpair(AF_UNIX, SOCK_SEQPACKET)`` needs
nothing: each datagram is one frame in SocketCAN's own ``struct can_frame`` layout
(16 bytes: 32-bit id with the EFF/RTR/ERR flags, length, 3 pad bytes, 8 data bytes), the
boundaries are kept, and a peer that dies is seen at once (the read returns end of file),
which is how the firmware process notices its parent is gone.

:class:`SocketPairBus` is a :class:`can.BusABC`; :func:`bus_pair` makes two connected
ends (one for the driver, one passed to the firmware process).
"""

from __future__ import annotations

import select
import socket
import struct
import time
from typing import Any

import can

CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
CAN_EFF_MASK = 0x1FFFFFFF
FRAME = struct.Struct("=IB3x8s")
"""SocketCAN's ``struct can_frame``."""
FRAME_SIZE = FRAME.size
_HEAD = struct.Struct("=IB")
"""The id and length at the start of a ``struct can_frame``."""
_DONTWAIT = socket.MSG_DONTWAIT
_time = time.time


def bus_pair(channel: str) -> tuple[socket.socket, socket.socket]:
    """Two connected seqpacket sockets: (driver end, firmware end)."""
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    for s in (a, b):  # room for a few ticks of a whole bus, both ways
        s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 18)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 18)
    return a, b


class SocketPairBus(can.BusABC):
    """One end of a :func:`bus_pair` as a python-can bus (see the module docstring)."""

    def __init__(self, channel: str, sock: socket.socket, **kwargs: Any) -> None:
        self.channel_info = f"socket pair {channel}"
        self._channel = channel
        self._sock = sock
        self._out = bytearray(FRAME_SIZE)
        self._in = bytearray(FRAME_SIZE)
        self._poll = select.poll()
        self._poll.register(sock.fileno(), select.POLLIN)
        self._closed = False
        self._unfiltered = True
        """No filters set: every frame is one the caller wants (python-can need not look)."""
        super().__init__(channel=channel, **kwargs)

    def fileno(self) -> int:
        """The socket's descriptor (for select/poll over several buses)."""
        return self._sock.fileno()

    def _apply_filters(self, filters: can.typechecking.CanFilters | None) -> None:
        # Filtering stays python-can's (in BusABC.recv); we only note whether there is any,
        # so that a frame need not be matched against no filters.
        self._unfiltered = not filters

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Write one frame; a full socket buffer or a dead peer is a :class:`can.CanError`."""
        can_id = msg.arbitration_id
        if msg.is_extended_id:
            can_id |= CAN_EFF_FLAG
        if msg.is_remote_frame:
            can_id |= CAN_RTR_FLAG
        if msg.is_error_frame:
            can_id |= CAN_ERR_FLAG
        data = msg.data
        FRAME.pack_into(self._out, 0, can_id, len(data), data)
        try:
            self._sock.send(self._out, _DONTWAIT)
        except BlockingIOError as exc:
            raise can.CanOperationError("transmit buffer full") from exc
        except OSError as exc:
            raise can.CanOperationError(f"the other end is gone ({exc})") from exc

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._closed:
            raise can.CanOperationError("the other end closed the bus")
        buf = self._in
        try:
            n = self._sock.recv_into(buf, FRAME_SIZE, _DONTWAIT)
        except BlockingIOError:
            if timeout == 0.0:
                return None, False
            ms = -1 if timeout is None else max(0, int(timeout * 1000.0 + 0.999))
            if not self._poll.poll(ms):
                return None, False
            try:
                n = self._sock.recv_into(buf, FRAME_SIZE, _DONTWAIT)
            except BlockingIOError:
                return None, False
            except OSError as exc:
                raise can.CanOperationError(f"receive failed ({exc})") from exc
        except OSError as exc:
            raise can.CanOperationError(f"receive failed ({exc})") from exc
        if n == 0:
            self._closed = True
            raise can.CanOperationError("the other end closed the bus")
        can_id, length = _HEAD.unpack_from(buf)
        if length > 8:
            length = 8
        msg = can.Message(
            timestamp=_time(),
            arbitration_id=can_id & CAN_EFF_MASK,
            is_extended_id=bool(can_id & CAN_EFF_FLAG),
            is_remote_frame=bool(can_id & CAN_RTR_FLAG),
            is_error_frame=bool(can_id & CAN_ERR_FLAG),
            dlc=length,
            data=buf[8:8 + length],  # a new bytearray: what can.Message keeps as it is
            channel=self._channel,
        )
        return msg, self._unfiltered

    def shutdown(self) -> None:
        """Close the socket."""
        super().shutdown()
        self._sock.close()
