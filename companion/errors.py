"""The companion's exceptions, in one tree.

Every error the companion raises on purpose derives from `IsolineError`, so
a caller can catch the whole family in one clause and let bugs through::

    IsolineError
    ├── LinkError                 the MAVLink link failed or cannot be used
    │   ├── LinkUrlError          a connection URL does not parse (also ValueError)
    │   ├── LinkClosed            the link was closed by us; no more messages
    │   ├── LinkLost              the transport failed under us (socket, serial)
    │   └── LinkNotOpened         the transport would not open: nothing was flown
    ├── VehicleError              the vehicle is not what we need
    │   ├── AutopilotNotFound     no autopilot heartbeat before the timeout
    │   ├── SigningNotSetUp       the autopilot did not sign after SETUP_SIGNING
    │   ├── StateTimeout          the vehicle did not reach a state in time
    │   │                         (also TimeoutError)
    │   └── UnsupportedMode       a flight mode the autopilot has not got
    │                             (also ValueError)
    ├── FakeAutopilotFailed       demo's fake autopilot would not start
    ├── SensorLost                the detector's source failed or would not open
    ├── CommandError              a COMMAND_LONG did not succeed
    │   ├── CommandDenied         the vehicle answered with a non-accepted result
    │   └── CommandTimeout        no final answer after every attempt
    └── MissionError              the mission cannot go on
        └── FailsafeTriggered     a failsafe ended it (``kind``, ``returns``)

The mission file's errors live with its schema, in ``companion.config``, so
that the fake autopilot, which imports nothing else of the companion, raises
the companion's own type: ``ConfigError`` (a file's field that cannot be
flown) and ``FieldTooLargeError`` (a simulated field too large to compute,
naming its key), both also ``ValueError``.

Errors from outside (``OSError``, ``serial.SerialException``, pymavlink's
``MAVError``) are translated once, at the edge where they happen, with the
original kept as ``__cause__``::

    raise LinkLost(str(exc)) from exc

Examples
--------
>>> err = CommandDenied(400, 1)
>>> str(err)
'MAV_CMD_COMPONENT_ARM_DISARM denied: MAV_RESULT_TEMPORARILY_REJECTED'
>>> err.command, err.result, isinstance(err, CommandError)
(400, 1, True)
>>> str(CommandTimeout(176, 3))
'MAV_CMD_DO_SET_MODE: no final COMMAND_ACK after 3 attempts'
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as _mavlink

__all__ = [
    "AutopilotNotFound",
    "CommandDenied",
    "CommandError",
    "CommandTimeout",
    "FailsafeTriggered",
    "FakeAutopilotFailed",
    "IsolineError",
    "LinkClosed",
    "LinkError",
    "LinkLost",
    "LinkNotOpened",
    "LinkUrlError",
    "MissionError",
    "SensorLost",
    "SigningNotSetUp",
    "StateTimeout",
    "UnsupportedMode",
    "VehicleError",
]


def _enum_name(enum: str, value: int) -> str:
    """Return the MAVLink name of `value` in `enum`, or ``ENUM(value)`` if unknown."""
    entry = _mavlink.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum}({value})"


class IsolineError(Exception):
    """Base of every error the companion raises on purpose."""


class LinkError(IsolineError):
    """The MAVLink link failed, or cannot be used."""


class LinkUrlError(LinkError, ValueError):
    """A connection URL such as ``udpin:10.41.1.2:14540`` does not parse.

    Parameters
    ----------
    url
        The URL as given.
    reason
        What is wrong with it, for a person to read.
    """

    def __init__(self, url: str, reason: str) -> None:
        super().__init__(f"{url!r}: {reason}")
        self.url = url
        self.reason = reason


class LinkClosed(LinkError):
    """The link was closed by its owner; it gives no more messages."""


class LinkLost(LinkError):
    """The transport failed under the link (socket error, serial unplugged)."""


class LinkNotOpened(LinkError):
    """The transport would not open (no such port, an address not ours): nothing was flown."""


class VehicleError(IsolineError):
    """The vehicle on the other end is not what the companion needs."""


class AutopilotNotFound(VehicleError):
    """No autopilot heartbeat arrived before the timeout.

    Parameters
    ----------
    timeout_s
        How long the companion waited [s, clock time].
    """

    def __init__(self, timeout_s: float) -> None:
        super().__init__(f"no autopilot heartbeat within {timeout_s:g} s")
        self.timeout_s = timeout_s


class StateTimeout(VehicleError, TimeoutError):
    """The vehicle's state did not become what was awaited in time.

    Parameters
    ----------
    what
        What was awaited, for a person to read (``"mode OFFBOARD"``).
    timeout_s
        How long the companion waited [s, clock time].
    """

    def __init__(self, what: str, timeout_s: float) -> None:
        super().__init__(f"vehicle not in {what} within {timeout_s:g} s")
        self.what = what
        self.timeout_s = timeout_s


class FakeAutopilotFailed(IsolineError):
    """The bundled fake autopilot (``demo``'s) would not start; the message says its log's why."""


class SensorLost(IsolineError):
    """The detector's source failed under us or would not open (``where``: the device).

    The intake goes silent and the sensor failsafe acts on the silence; the
    runner tries to open the source again meanwhile.
    """

    def __init__(self, where: str, why: str) -> None:
        self.where = where
        self.why = why
        super().__init__(f"{where}: {why}")


class SigningNotSetUp(VehicleError):
    """The autopilot did not start signing after SETUP_SIGNING (``link.signing.setup``)."""


class UnsupportedMode(VehicleError, ValueError):
    """A flight mode name or number the autopilot has not got.

    Parameters
    ----------
    autopilot
        The autopilot family's name (``"PX4"``, ``"ARDUPILOT"``...).
    mode
        The mode name that was asked for.
    """

    def __init__(self, autopilot: str, mode: str) -> None:
        super().__init__(f"{autopilot} has no flight mode {mode!r}")
        self.autopilot = autopilot
        self.mode = mode


class CommandError(IsolineError):
    """A COMMAND_LONG did not succeed.

    Parameters
    ----------
    command
        The MAV_CMD number.
    """

    def __init__(self, command: int, message: str) -> None:
        super().__init__(message)
        self.command = command

    @property
    def command_name(self) -> str:
        """The MAV_CMD name, e.g. ``"MAV_CMD_DO_SET_MODE"``."""
        return _enum_name("MAV_CMD", self.command)


class CommandDenied(CommandError):
    """The vehicle answered a command with a result other than ACCEPTED.

    Parameters
    ----------
    command
        The MAV_CMD number.
    result
        The MAV_RESULT number (DENIED, TEMPORARILY_REJECTED, FAILED...).
    """

    def __init__(self, command: int, result: int) -> None:
        super().__init__(
            command,
            f"{_enum_name('MAV_CMD', command)} denied: {_enum_name('MAV_RESULT', result)}",
        )
        self.result = result

    @property
    def result_name(self) -> str:
        """The MAV_RESULT name, e.g. ``"MAV_RESULT_DENIED"``."""
        return _enum_name("MAV_RESULT", self.result)


class CommandTimeout(CommandError):
    """No final COMMAND_ACK arrived after every attempt.

    Parameters
    ----------
    command
        The MAV_CMD number.
    attempts
        How many times the command was sent.
    """

    def __init__(self, command: int, attempts: int) -> None:
        super().__init__(
            command,
            f"{_enum_name('MAV_CMD', command)}: no final COMMAND_ACK after {attempts} attempts",
        )
        self.attempts = attempts


class MissionError(IsolineError):
    """The mission cannot go on; the mission layer derives its errors from this."""


class FailsafeTriggered(MissionError):
    """A failsafe ended the mission.

    Parameters
    ----------
    kind
        Which failsafe: ``pilot_takeover``, ``autopilot_failsafe`` (the
        autopilot left our mode itself, with an alert: its offboard-loss, GPS,
        battery or geofence failsafe), ``autopilot_reboot`` (its clock started
        again: a fresh autopilot, never commanded again), ``link_lost``, ``sensor_silent``,
        ``time_budget``, ``battery_reserve``, or the phase whose command or
        wait failed.
    message
        What happened, for a person to read.
    returns
        Whether the companion commands the return (RTL or land) afterwards;
        never after a pilot takeover or the autopilot's own failsafe, where
        the pilot or the autopilot has the vehicle.
    """

    def __init__(self, kind: str, message: str, *, returns: bool) -> None:
        super().__init__(f"{kind}: {message}")
        self.kind = kind
        self.message = message
        self.returns = returns
