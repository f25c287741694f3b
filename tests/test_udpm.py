"""ej_drake.hardware.udpm speaks LCM's udpm wire format: messages published by the
``lcm`` package arrive through UdpmBus and the other way round, short ones and
fragmented ones; what is not LCM's is dropped and counted; a bad URL is refused."""

import random
import select
import socket
import struct
import time

import lcm
import pytest

from ej_drake.errors import ScenarioError
from ej_drake.hardware.bus import connect, receive_threads
from ej_drake.hardware.udpm import SHORT_MAX, UdpmBus

# On channel EJ_TEST (7 bytes): up to SHORT_MAX - 8 bytes of data go in one LC02
# datagram from UdpmBus, one more byte in LC03 fragments; 76800 is two fragments.
SIZES = (0, 300, SHORT_MAX - 8, SHORT_MAX - 7, 5120, 76800)


def _url() -> str:
    """A port of its own (the other xdist worker's traffic stays off it)."""
    return f"udpm://239.255.76.67:{random.randrange(30000, 60000)}?ttl=0"


def _payload(n: int) -> bytes:
    return bytes((7 * i + n) % 256 for i in range(n))


def _until(condition, handle, timeout=5.0):
    end = time.monotonic() + timeout
    while not condition() and time.monotonic() < end:
        handle()
    return condition()


def test_the_lcm_package_and_udpmbus_understand_each_other():
    url = _url()
    theirs, ours = lcm.LCM(url), UdpmBus(url)
    to_ours, to_theirs = [], []
    ours.subscribe("EJ_TEST", lambda c, d: to_ours.append((c, d)))
    theirs.subscribe("EJ_TEST", lambda c, d: to_theirs.append((c, d)))
    ours.subscribe("EJ_OTHER", lambda c, d: pytest.fail("a message on another channel"))

    def handle_ours():
        if select.select([ours.fileno()], [], [], 0.05)[0]:
            ours.handle()

    for n in SIZES:
        theirs.publish("EJ_TEST", _payload(n))
        assert _until(lambda n=n: any(d == _payload(n) for _, d in to_ours), handle_ours), n
    assert all(c == "EJ_TEST" for c, _ in to_ours)
    to_theirs.clear()  # their own messages come back to them too
    for n in SIZES:
        ours.publish("EJ_TEST", _payload(n))
        assert _until(
            lambda n=n: ("EJ_TEST", _payload(n)) in to_theirs, lambda: theirs.handle_timeout(50)
        ), n
    assert ours.discarded == 0
    ours.close()


def test_what_is_not_lcm_is_dropped_and_counted():
    url = _url()
    bus = UdpmBus(url)
    got = []
    bus.subscribe("EJ_TEST", lambda c, d: got.append(d))
    group, port = url[len("udpm://") :].split("?")[0].split(":")
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    long = struct.Struct(">IIIIHH")
    garbage = [
        b"LC0",  # too short
        b"XXXXYYYYEJ_TEST\0data",  # not LCM's magic
        b"LC02\0\0\0\1" + b"C" * 80 + b"\0d",  # a channel name over 63 bytes
        long.pack(0x4C433033, 5, 0xFFFFFFFF, 0, 0, 1) + b"EJ_TEST\0x",  # 4 GiB message
        long.pack(0x4C433033, 6, 100, 0, 0, 0) + b"EJ_TEST\0" + b"y" * 10,  # no fragments
        long.pack(0x4C433033, 7, 10, 0, 0, 1) + b"EJ_TEST\0" + b"z" * 20,  # past its end
    ]
    for g in garbage:
        raw.sendto(g, (group, int(port)))
    lcm.LCM(url).publish("EJ_TEST", b"good")

    def handle():
        if select.select([bus.fileno()], [], [], 0.05)[0]:
            bus.handle()

    assert _until(lambda: got == [b"good"] and bus.discarded == len(garbage), handle)
    bus.close()


@pytest.mark.parametrize(
    "url",
    [
        "udpm://300.1.2.3:7667?ttl=0",
        "udpm://239.255.76.67:notaport",
        "udpm://239.255.76.67:99999",
        "udpm://x:1",
    ],
)
def test_a_bad_udpm_url_is_refused_with_one_line(url):
    with pytest.raises(ScenarioError, match="LCM refuses"):
        connect(url)


def test_connect_gives_udpmbus_for_udpm_and_the_lcm_package_otherwise():
    bus = connect(_url())
    assert isinstance(bus, UdpmBus) and receive_threads(bus) == []
    bus.close()
    assert not isinstance(connect("memq://"), UdpmBus)
