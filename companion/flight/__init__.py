"""Flights from the command line: a module a command, and the pricing on its own.

Each command, its module::

    fly       onboard.py     connect to an autopilot and fly the mission
    demo      rehearsal.py   start the fake autopilot on loopback (fake_process.py:
                             the child, its process group, its journal), fly against it
    simulate  offline.py     fly the mission offline, no MAVLink
    replay    playback.py    re-run the tracker and the estimate from a flight.jsonl
    check     briefing.py    what the mission will do and cost, and what looks wrong
    sensor    republish.py   a detector's source republished on MAVLink (--publish)
    view      view.py        the live map's page for a finished flight (companion.live)

``fly`` and ``demo`` share one flight over a link (``over_link.py``). What a
flight costs is priced in ``pricing.py`` and what would go wrong on the
simulated field found in ``field_checks.py``: both pure, neither beside a
subprocess; a mission's scale from its simulated region in ``region_scale.py``,
the height it flies in ``height_plan.py``. The CLI (``companion/cli.py``)
parses and prints; it calls the names below.
"""

from companion.flight.briefing import check
from companion.flight.fake_process import fake_autopilot, journal_t
from companion.flight.field_checks import map_gap, mission_warnings, reading_resolution
from companion.flight.offline import simulate_to
from companion.flight.onboard import fly, read_truth, resume_from
from companion.flight.over_link import FlightLimits, outcome_exit_code
from companion.flight.playback import Replayed, replay, replay_record
from companion.flight.pricing import Overheads, flown_speed_m_s, narrow_mouths, overheads
from companion.flight.region_scale import scale_warning, scaled_to_region
from companion.flight.rehearsal import demo
from companion.flight.republish import republish, sensor_from_words
from companion.flight.view import view

__all__ = [
    "FlightLimits",
    "Overheads",
    "Replayed",
    "check",
    "demo",
    "fake_autopilot",
    "flown_speed_m_s",
    "fly",
    "journal_t",
    "map_gap",
    "mission_warnings",
    "narrow_mouths",
    "outcome_exit_code",
    "overheads",
    "read_truth",
    "reading_resolution",
    "replay",
    "replay_record",
    "republish",
    "resume_from",
    "scale_warning",
    "scaled_to_region",
    "sensor_from_words",
    "simulate_to",
    "view",
]
