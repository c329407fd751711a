"""Connection URLs: ``udpin:``, ``udpout:``, ``tcp:`` (HOST:PORT) and ``serial:`` (DEVICE:BAUD).

The same spelling as MAVProxy and pymavlink's ``mavutil``, minus their
guesses: the scheme is required, and ``udp:`` is refused because it means
"listen" in one tool and "send" in another.

=========================  ==============================================
``udpin:10.41.1.2:14540``  listen on a UDP port of one interface (the one
                           the autopilot's link comes in on); answer
                           only the autopilot that spoke first
                           (`companion.mavlink.peer`)
``udpout:127.0.0.1:14580`` send to a UDP address; answers come back to us
``tcp:127.0.0.1:5760``     TCP client (ArduPilot SITL), reconnects
``serial:/dev/ttyACM0:57600`` serial port at a baud rate
=========================  ==============================================

Examples
--------
>>> parse_url("udpin:10.41.1.2:14540")
LinkUrl(scheme='udpin', host='10.41.1.2', port=14540)
>>> listens_everywhere(parse_url("udpin:0.0.0.0:14540"))
True
>>> [off_host(parse_url(u)) for u in ("udpin:10.41.1.2:14540", "tcp:127.0.0.1:5760")]
[True, False]
>>> parse_url("serial:/dev/ttyUSB0:921600").baud
921600
>>> parse_url("tcp:[::1]:5760").host
'::1'
>>> parse_url("udp:127.0.0.1:14550")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
companion.errors.LinkUrlError: 'udp:127.0.0.1:14550': scheme 'udp' is ambiguous: use udpin: ...
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

from companion.errors import LinkUrlError

__all__ = ["LinkUrl", "Scheme", "listens_everywhere", "off_host", "parse_url"]

Scheme = Literal["udpin", "udpout", "tcp", "serial"]
_SCHEMES: tuple[Scheme, ...] = ("udpin", "udpout", "tcp", "serial")


@dataclass(frozen=True)
class LinkUrl:
    """A parsed connection URL.

    Attributes
    ----------
    scheme
        ``"udpin"``, ``"udpout"``, ``"tcp"`` or ``"serial"``.
    host
        Host name or address; for ``serial``, the device path.
    port
        UDP/TCP port; for ``serial``, the baud rate [bit/s].
    """

    scheme: Scheme
    host: str
    port: int

    @property
    def device(self) -> str:
        """The serial device path (``serial`` only)."""
        return self.host

    @property
    def baud(self) -> int:
        """The serial baud rate [bit/s] (``serial`` only)."""
        return self.port

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host and self.scheme != "serial" else self.host
        return f"{self.scheme}:{host}:{self.port}"


def parse_url(url: str) -> LinkUrl:
    """Parse a connection URL.

    Parameters
    ----------
    url
        E.g. ``"udpin:10.41.1.2:14540"`` or ``"serial:/dev/ttyACM0:57600"``.

    Returns
    -------
    LinkUrl

    Raises
    ------
    LinkUrlError
        If the scheme is missing or unknown, the host or device is empty, or
        the port or baud rate is not a number in range. The message names
        what is wrong.
    """
    scheme, sep, rest = url.partition(":")
    if not sep:
        raise LinkUrlError(url, f"no scheme: expected one of {', '.join(_SCHEMES)}")
    if scheme == "udp":
        raise LinkUrlError(
            url, "scheme 'udp' is ambiguous: use udpin: to listen or udpout: to send"
        )
    if scheme not in _SCHEMES:
        raise LinkUrlError(url, f"unknown scheme {scheme!r}: expected one of {', '.join(_SCHEMES)}")
    what = "baud rate" if scheme == "serial" else "port"
    host, sep, number = rest.rpartition(":")
    if not sep:
        raise LinkUrlError(
            url,
            f"expected {scheme}:{'DEVICE' if scheme == 'serial' else 'HOST'}:"
            f"{'BAUD' if scheme == 'serial' else 'PORT'}",
        )
    if scheme != "serial" and host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not host:
        raise LinkUrlError(url, "empty device" if scheme == "serial" else "empty host")
    if not number.isdigit():
        raise LinkUrlError(url, f"{what} {number!r} is not a whole number")
    value = int(number)
    if scheme == "serial":
        if value <= 0:
            raise LinkUrlError(url, f"baud rate must be > 0, got {value}")
    else:
        lowest = 0 if scheme == "udpin" else 1  # udpin:HOST:0 binds any free port
        if not lowest <= value <= 65535:
            raise LinkUrlError(url, f"port must be in {lowest}..65535, got {value}")
    return LinkUrl(cast(Scheme, scheme), host, value)


_EVERY_INTERFACE = ("0.0.0.0", "::", "*")


def listens_everywhere(url: LinkUrl) -> bool:
    """Whether `url` listens on every interface (``udpin:0.0.0.0``, ``udpin:[::]``).

    Anyone who can reach the port can then speak for the autopilot and the
    sensor: without MAVLink 2 signing, bind the autopilot's interface instead.
    """
    return url.scheme == "udpin" and url.host in _EVERY_INTERFACE


def off_host(url: LinkUrl) -> bool:
    """Whether `url` reaches past this computer: a network others may share.

    Loopback (``127.0.0.0/8``, ``localhost``, ``::1``) and serial ports are
    this computer's own; any other address is a network where, without
    signing, a stranger who can send from (or spoof) the autopilot's address
    speaks for it.
    """
    if url.scheme == "serial":
        return False
    host = url.host.strip("[]").lower()
    return not (host == "localhost" or host == "::1" or host.startswith("127."))
