"""LCM's UDP multicast transport, received in the calling thread.

The ``lcm`` package receives every datagram in a thread of its own and hands it to
the application through a pipe: two wake-ups per message where the real-time loops
need one. :class:`UdpmBus` speaks the same wire format on the same multicast group
and port (so a driver built on the ``lcm`` C library, Drake's LCM systems or
``lcm-spy`` talk to it unchanged), and its socket is the descriptor the loop waits
on: the datagram is read and dispatched by the loop itself. Measured with an echo
pair (docs/hardware.md, "Real time in Python"): round-trip p99 110 us against
231-273 us through the ``lcm`` package with the same polling.

The wire format (LCM's udpm provider, messages and fragments):

* a message of up to :data:`SHORT_MAX` bytes of channel name + 1 + data is one
  datagram: ``"LC02"``, a sequence number (uint32, big-endian), the channel name,
  a zero byte, the data;
* a longer one is sent in fragments: ``"LC03"``, the sequence number, the data's
  size, the fragment's offset in the data (uint32 each), the fragment's number and
  the number of fragments (uint16 each); the first fragment carries the channel
  name and its zero byte before its part of the data.

The sockets are set up as LCM sets up its own: the receiving one bound to the group
and port with SO_REUSEADDR (every process on the host gets every datagram), both
members of the group, the sending one with the URL's ``ttl`` and multicast loopback
on (``recv_buf_size`` in the URL is not read). Datagrams that are not LCM's (too
short, another magic, a channel name longer than 63 bytes, a fragment outside its
message, of no fragment count or of a message over 256 MiB) are dropped and counted
in :attr:`UdpmBus.discarded`, as LCM drops them. LCM sends up to 1400 bytes (older
releases) or 65 499 bytes (1.5) as one datagram; both arrive here.
"""

from __future__ import annotations

import socket
import struct
from urllib.parse import parse_qs, urlsplit

MAGIC_SHORT, MAGIC_LONG = 0x4C433032, 0x4C433033
#: Channel name + 1 + data above this go in fragments (LCM's short-message limit).
SHORT_MAX = 1400
#: Bytes of a fragment after its header (LCM's fragment payload).
FRAGMENT = 65487
MAX_CHANNEL = 63
#: Larger fragmented messages are dropped (LCM's limit), as are fragments beyond
#: MAX_PENDING messages in reassembly at once (the oldest goes).
MAX_MESSAGE, MAX_PENDING = 1 << 28, 64
_SHORT = struct.Struct(">II")
_LONG = struct.Struct(">IIIIHH")
DEFAULT = ("239.255.76.67", 7667)


def parse(url: str):
    """(group, port, ttl) of a ``udpm://GROUP:PORT?ttl=N`` URL; ValueError if it is
    not one."""
    parts = urlsplit(url)
    if parts.scheme != "udpm":
        raise ValueError(f"not a udpm URL: {url}")
    host, _, port = parts.netloc.partition(":")
    socket.inet_aton(host or DEFAULT[0])  # raises on a bad address
    query = parse_qs(parts.query)
    ttl = int(query.get("ttl", ["0"])[0])
    port = int(port) if port else DEFAULT[1]
    if not 0 < port <= 65535 or not 0 <= ttl <= 255:
        raise ValueError(f"port {port} or ttl {ttl} out of range")
    return host or DEFAULT[0], port, ttl


class UdpmBus:
    """The part of ``lcm.LCM``'s interface the loops use (``subscribe``,
    ``unsubscribe``, ``publish``, ``fileno``, ``handle``) on a udpm URL, with the
    datagrams received by whoever calls :meth:`handle` (module docstring).
    ``subscribe`` takes an exact channel name (no regular expressions)."""

    def __init__(self, url: str):
        self.url = url
        group, port, ttl = parse(url)
        self._dest = (group, port)
        mreq = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton("0.0.0.0"))
        self._rx = self._tx = None
        try:
            self._rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
            self._tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
            self._rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._rx.bind((group, port))
            self._rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
            self._rx.setblocking(False)
            self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, ttl)
            self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            self._tx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
        except (OSError, OverflowError):
            self.close()
            raise
        self._handlers: dict = {}
        self._fragments: dict = {}
        self._seq = 0
        self.discarded = 0

    # --- the lcm.LCM interface -------------------------------------------------
    def subscribe(self, channel: str, handler):
        self._handlers.setdefault(channel.encode(), []).append(handler)
        return (channel.encode(), handler)

    def unsubscribe(self, subscription) -> None:
        channel, handler = subscription
        handlers = self._handlers.get(channel, [])
        if handler in handlers:
            handlers.remove(handler)

    def fileno(self) -> int:
        return self._rx.fileno()

    def publish(self, channel: str, data: bytes) -> None:
        name = channel.encode()
        if len(name) > MAX_CHANNEL:
            raise ValueError(f"LCM channel name longer than {MAX_CHANNEL} bytes: {channel}")
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFFFFFFFF
        if len(name) + 1 + len(data) <= SHORT_MAX:
            self._tx.sendto(
                b"".join((_SHORT.pack(MAGIC_SHORT, seq), name, b"\0", data)), self._dest
            )
            return
        first = FRAGMENT - (len(name) + 1)
        n = 1 + -(-(len(data) - first) // FRAGMENT)
        head = _LONG.pack(MAGIC_LONG, seq, len(data), 0, 0, n)
        self._tx.sendto(b"".join((head, name, b"\0", data[:first])), self._dest)
        offset = first
        for k in range(1, n):
            head = _LONG.pack(MAGIC_LONG, seq, len(data), offset, k, n)
            self._tx.sendto(head + data[offset : offset + FRAGMENT], self._dest)
            offset += FRAGMENT

    def handle(self) -> None:
        """Read one datagram (if any is waiting) and dispatch the message it completes."""
        try:
            packet, sender = self._rx.recvfrom(65536)
        except BlockingIOError:
            return
        message = self._message(packet, sender)
        if message is not None:
            channel, data = message
            for handler in list(self._handlers.get(channel, ())):
                handler(channel.decode(errors="replace"), data)

    def close(self) -> None:
        for sock in (self._rx, self._tx):
            if sock is not None:
                sock.close()

    # --- the wire format -------------------------------------------------------
    def _message(self, packet: bytes, sender):
        """(channel, data) of a complete message, or None (a fragment kept, or a
        datagram dropped and counted)."""
        if len(packet) < _SHORT.size:
            return self._discard()
        magic = _SHORT.unpack_from(packet)[0]
        if magic == MAGIC_SHORT:
            end = packet.find(b"\0", _SHORT.size, _SHORT.size + MAX_CHANNEL + 1)
            if end < 0:
                return self._discard()
            return packet[_SHORT.size : end], packet[end + 1 :]
        if magic != MAGIC_LONG or len(packet) < _LONG.size:
            return self._discard()
        _, seq, size, offset, number, count = _LONG.unpack_from(packet)
        if size > MAX_MESSAGE or count == 0 or number >= count:
            return self._discard()
        body, channel = _LONG.size, None
        if number == 0:
            end = packet.find(b"\0", body, body + MAX_CHANNEL + 1)
            if end < 0:
                return self._discard()
            channel, body = packet[body:end], end + 1
        key = (sender, seq)
        entry = self._fragments.get(key)
        part = packet[body:]
        if offset + len(part) > size:
            self._fragments.pop(key, None)
            return self._discard()
        if entry is None or len(entry[1]) != size:
            if len(self._fragments) >= MAX_PENDING:  # the oldest: a lost fragment's
                del self._fragments[next(iter(self._fragments))]
            entry = self._fragments[key] = [None, bytearray(size), count]
        entry[1][offset : offset + len(part)] = part
        if channel is not None:
            entry[0] = channel
        entry[2] -= 1
        if entry[2] > 0:
            return None
        del self._fragments[key]
        return (entry[0], bytes(entry[1])) if entry[0] is not None else self._discard()

    def _discard(self):
        self.discarded += 1
        return None
