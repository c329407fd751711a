"""Lockstep with the companion: the sim never runs ahead of what it has taken in.

A simulator on a host that cannot keep up with its ``--speedup`` runs behind
its schedule (``SimClock``), and a companion on the autopilot's clock waits
as long as the autopilot does. What no clock can hide is the companion's own
latency: the CPU it spends between a reading and the setpoint it answers
with costs sim time in proportion to the speed-up, so a flight at 200x is
not the flight at 5x. In lockstep the companion says how far in the
autopilot's time it has got, and the sim does not step past that by more
than ``lead_s``. It is the role PX4 SITL's lockstep scheduler plays between
the flight stack and its simulator, here between the simulated vehicle and
its companion.

The protocol, over the companion's own MAVLink link:

- the companion sends SYSTEM_TIME with ``time_unix_usec`` 0 and
  ``time_boot_ms`` = the autopilot's time up to which it has handled
  everything it received (as PX4 and ArduPilot ignore such a SYSTEM_TIME, it
  is harmless to send to a real vehicle); the fake puts it on the sim's time
  (after a reboot of the autopilot, from that boot), which is what this
  module is told (``reached_ms``);
- from the first such message the link is a lockstep client: the fake sends
  it its SYSTEM_TIME every tick, so that the companion learns the sim's time
  at the sim's resolution, and waits for it before each step; neither the
  reports nor these SYSTEM_TIMEs meet the link's faults (a lost one would
  stall both sides);
- a client silent for ``grace_s`` of wall time is not waited for (a companion
  that died must meet the autopilot's own failsafes, as on a real vehicle);
  the wait resumes when it speaks again.

The state is pure: wall time is passed in.

>>> lock = Lockstep(lead_s=0.05, grace_s=2.0)
>>> lock.may_step(1.0, wall_s=0.0)  # no client yet: free running
True
>>> lock.report("companion", 900, wall_s=0.0)
>>> lock.may_step(1.0, wall_s=0.1), lock.may_step(0.95, wall_s=0.1)
(False, True)
>>> lock.may_step(1.0, wall_s=2.2)  # silent for 2.2 s of wall time: not waited for
True
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Lockstep"]


@dataclass
class _Client:
    reached_ms: int  # the autopilot's time it has handled everything up to [ms]
    heard_wall_s: float  # when it last said so [s, wall]


class Lockstep:
    """How far the lockstep clients have got, and whether the sim may step on.

    Parameters
    ----------
    lead_s
        Sim time the sim may run ahead of the slowest client [s].
    grace_s
        Wall time after which a silent client is not waited for [s].
    """

    def __init__(self, *, lead_s: float = 0.05, grace_s: float = 2.0) -> None:
        self.lead_s = lead_s
        self.grace_s = grace_s
        self.clients: dict[str, _Client] = {}
        self.waited_wall_s = 0.0  # wall time spent waiting for clients, in all
        self.gave_up = 0  # times a silent client stopped being waited for

    def report(self, client: str, reached_ms: int, *, wall_s: float) -> None:
        """``client`` has handled everything up to the autopilot's ``reached_ms``."""
        known = self.clients.get(client)
        if known is None:
            self.clients[client] = _Client(reached_ms, wall_s)
        else:
            known.reached_ms = max(known.reached_ms, reached_ms)
            known.heard_wall_s = wall_s

    def live(self, client: str, *, wall_s: float) -> bool:
        """Whether ``client`` is a lockstep client, and one still waited for."""
        known = self.clients.get(client)
        return known is not None and wall_s - known.heard_wall_s <= self.grace_s

    def forget(self, client: str) -> None:
        self.clients.pop(client, None)

    def may_step(self, t: float, *, wall_s: float) -> bool:
        """Whether the sim may step to ``t`` [s]: every live client is within ``lead_s``."""
        for name, client in self.clients.items():
            if not self.live(name, wall_s=wall_s):
                continue
            if client.reached_ms < round((t - self.lead_s) * 1000.0):
                return False
        return True

    def waiting_for(self, t: float, *, wall_s: float) -> float | None:
        """Wall time [s] left before the clients holding step ``t`` stop being waited for."""
        left = [
            self.grace_s - (wall_s - c.heard_wall_s)
            for c in self.clients.values()
            if wall_s - c.heard_wall_s <= self.grace_s
            and c.reached_ms < round((t - self.lead_s) * 1000.0)
        ]
        return max(left) if left else None
