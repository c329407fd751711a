"""Connection URL parsing: what parses, and the errors for what does not."""

from __future__ import annotations

import pytest

from companion.errors import LinkError, LinkUrlError
from companion.mavlink.url import LinkUrl, parse_url


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("udpin:0.0.0.0:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udpin:127.0.0.1:0", LinkUrl("udpin", "127.0.0.1", 0)),
        ("udpout:127.0.0.1:14580", LinkUrl("udpout", "127.0.0.1", 14580)),
        ("tcp:localhost:5760", LinkUrl("tcp", "localhost", 5760)),
        ("tcp:[::1]:5760", LinkUrl("tcp", "::1", 5760)),
        ("serial:/dev/ttyACM0:57600", LinkUrl("serial", "/dev/ttyACM0", 57600)),
        (
            "serial:/dev/serial/by-id/usb-Hex_ProfiCNC:115200",
            LinkUrl("serial", "/dev/serial/by-id/usb-Hex_ProfiCNC", 115200),
        ),
    ],
)
def test_good_urls(url: str, expected: LinkUrl) -> None:
    assert parse_url(url) == expected


def test_str_round_trips() -> None:
    for url in ("udpin:0.0.0.0:14540", "tcp:[::1]:5760", "serial:/dev/ttyUSB0:921600"):
        assert str(parse_url(url)) == url


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("127.0.0.1:14550", "unknown scheme '127.0.0.1'"),
        ("localhost", "no scheme"),
        ("udp:127.0.0.1:14550", "ambiguous: use udpin: to listen or udpout: to send"),
        ("http://127.0.0.1:80", "unknown scheme 'http'"),
        ("udpin:14540", "expected udpin:HOST:PORT"),
        ("udpin::14540", "empty host"),
        ("udpout:127.0.0.1:0", "port must be in 1..65535, got 0"),
        ("tcp:127.0.0.1:70000", "port must be in 1..65535, got 70000"),
        ("tcp:127.0.0.1:port", "port 'port' is not a whole number"),
        ("tcp:127.0.0.1:-5", "port '-5' is not a whole number"),
        ("serial:/dev/ttyACM0", "expected serial:DEVICE:BAUD"),
        ("serial::57600", "empty device"),
        ("serial:/dev/ttyACM0:fast", "baud rate 'fast' is not a whole number"),
        ("serial:/dev/ttyACM0:0", "baud rate must be > 0"),
    ],
)
def test_bad_urls_say_what_is_wrong(url: str, message: str) -> None:
    with pytest.raises(LinkUrlError) as info:
        parse_url(url)
    assert message in str(info.value)
    assert str(info.value).startswith(repr(url))
    assert info.value.url == url
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, LinkError)
