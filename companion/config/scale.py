"""No tuning across scale: the defaults that are lengths, times or budgets follow the mission.

Every default of the trackers was sized on the paper's scenes: regions about
3 m across, flown at 1 m/s with a reading every 0.2 m. A survey crew flies
regions of hundreds of metres at 3-10 m/s with a reading every few seconds.
Rather than a second set of numbers, each default is the paper's value times
the factor its unit calls for, from three facts of the mission:

- ``s``, the mission's length scale: ``mission.scale_m`` [m] when the file
  gives it (about a third of the region's width, or the radius of the
  boundary's tightest bends; the paper's scenes are 1), else the distance
  between two readings over the paper's 0.2 m. A mission whose readings are
  0.2 m apart or closer, with no ``scale_m``, is at the paper's scale or
  finer and keeps every default as it is (its speed included: the paper's
  own scenes are flown at 0.5-1 m/s);
- ``v``, the cruise speed [m/s] (``mission.cruise_speed_m_s``);
- ``f``, the sensor's rate [Hz] (``sensor.rate_hz``).

The laws, by what a key measures:

==============  ================================  ==========================
law             factor on the paper's value       e.g.
==============  ================================  ==========================
``length``      ``s``                             look-ahead, closure radius
``per_length``  ``1 / s``                         a gradient prior [1/m]
``per_area``    ``1 / s^2``                       a gradient's random walk
``fly_time``    ``s / v``: the time to fly it     a time budget
``turn_rate``   ``v / s``                         the heading's turn rate
``readings``    ``5 / f``: as many readings       the step-mode dwell
``window``      the larger of ``fly_time`` and    the follower's fit window
                ``readings``
==============  ================================  ==========================

A key written in the file is never changed. :func:`derive_defaults` fills in
the others on the raw mapping, before validation, and says for each what it
chose and why (``companion check`` prints it).

>>> raw = {"sensor": {"rate_hz": 1.0}, "mission": {"start_m": [0, 0], "cruise_speed_m_s": 5.0}}
>>> filled, derived = derive_defaults(raw, lambda key: {"a.length": 1.0}[key],
...                                   laws={"a.length": "length"})
>>> filled["a"]["length"], derived[0].why
(25.0, 's 25 x 1')
>>> mission_scale(raw)
(25.0, "from the 5 m between readings (cruise 5 m/s / sensor 1 Hz) over the paper's 0.2 m")
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

from companion.config.sim_vehicle import VehicleConfig

__all__ = [
    "LAWS",
    "PAPER_READING_SPACING_M",
    "Derived",
    "Law",
    "derive_defaults",
    "mission_scale",
    "scaled_mission",
]

Law = Literal["length", "per_length", "per_area", "fly_time", "turn_rate", "readings", "window"]

PAPER_READING_SPACING_M = 0.2  # the paper's scenes: 1 m/s, 5 readings a second
PAPER_SPEED_M_S = 1.0
PAPER_RATE_HZ = 5.0
_DEFAULT_SPEED_M_S = 1.0  # mission.cruise_speed_m_s and sensor.rate_hz when the file is silent
_DEFAULT_RATE_HZ = 5.0
_VEHICLE_SPEED_M_S = (
    1.5  # sim.vehicle's defaults (companion.config.sim_vehicle), for scaled_mission
)
_VEHICLE_ACCEL_M_S2 = 2.0

# Every default that is a length, a time or a budget, by the law that scales it.
# (Failsafe timeouts and the autopilot's own limits are the vehicle's, not the
# survey's, and stay as they are.)
LAWS: dict[str, Law] = {
    "mission.time_budget_s": "fly_time",
    "mission.sample_dwell_s": "readings",
    "mission.settle_tolerance_m": "length",
    "mission.acquire.probe_radius_m": "length",
    "mission.acquire.max_climb_m": "length",
    "mission.tracker.kp_m": "length",
    "mission.tracker.ki_m": "length",
    "mission.tracker.kd_m": "length",
    "mission.tracker.max_arc_step_m": "length",
    "mission.tracker.max_radial_step_m": "length",
    "mission.tracker.min_radius_m": "length",
    "mission.tracker.ekf.process_std_per_m": "per_length",
    "mission.tracker.ekf.gradient_std_per_m": "per_area",
    "mission.tracker.ekf.initial_gradient_per_m": "per_length",
    "mission.tracker.contour.lookahead_m": "length",
    "mission.tracker.contour.approach_length_m": "length",
    "mission.tracker.contour.max_turn_rate_rad_s": "turn_rate",
    "mission.tracker.contour.fit_window_s": "window",
    "mission.tracker.contour.tangent_window_m": "length",
    "mission.tracker.contour.pursuit_lookahead_m": "length",
    "mission.tracker.contour.gp_length_m": "length",
    "mission.tracker.contour.max_shift_m": "length",
    "mission.tracker.contour.probe_radius_m": "length",
    "mission.tracker.contour.search_max_m": "length",
    "mission.tracker.contour.lost_after_m": "length",
    "mission.tracker.contour.closure_radius_m": "length",
    "mission.tracker.contour.closure_away_m": "length",
    "mission.tracker.contour.second_look_length_m": "length",
    "mission.tracker.contour.second_look_lead_m": "length",
    "mission.tracker.contour.second_look_offset_m": "length",
    "mission.tracker.contour.max_path_m": "length",
    "mission.tracker.contour.max_time_s": "fly_time",
    "mission.tracker.lawnmower.line_spacing_m": "length",
    "mission.tracker.lawnmower.waypoint_tolerance_m": "length",
    "mission.tracker.lawnmower.grid_spacing_m": "length",
    "mission.tracker.lawnmower.kriging_length_m": "length",
    "mission.tracker.lawnmower.max_path_m": "length",
    "mission.tracker.lawnmower.max_time_s": "fly_time",
}


@dataclass(frozen=True)
class Derived:
    """One default the mission's scale chose: its dotted key, value and reason."""

    key: str
    value: float
    why: str


def _number(section: Any, key: str, default: float) -> float | None:
    """``section[key]`` as a positive number, the default when absent; None if unusable."""
    if not isinstance(section, Mapping):
        return default if section is None else None
    value = section.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        return None  # validation names the key; nothing is derived from it
    return float(value)


def _facts(raw: Mapping[str, Any]) -> tuple[float, float] | None:
    """(cruise speed [m/s], sensor rate [Hz]) of a raw mission, None if unusable."""
    mission, sensor = raw.get("mission"), raw.get("sensor")
    speed = _number(mission, "cruise_speed_m_s", _DEFAULT_SPEED_M_S)
    rate = _number(sensor, "rate_hz", _DEFAULT_RATE_HZ)
    if speed is None or rate is None:
        return None
    return speed, rate


def mission_scale(raw: Mapping[str, Any]) -> tuple[float, str] | None:
    """The mission's length scale ``s`` [m] and where it came from; None if unreadable."""
    mission = raw.get("mission")
    if isinstance(mission, Mapping) and "scale_m" in mission:
        given = _number(mission, "scale_m", 1.0)
        return None if given is None else (given, "mission.scale_m, given")
    facts = _facts(raw)
    if facts is None:
        return None
    speed, rate = facts
    spacing_m = speed / rate
    if spacing_m <= PAPER_READING_SPACING_M:
        return 1.0, (
            f"the paper's scale: readings {spacing_m:.3g} m apart (cruise {speed:g} m/s / "
            f"sensor {rate:g} Hz), at most its {PAPER_READING_SPACING_M:g} m"
        )
    why = (
        f"from the {spacing_m:.3g} m between readings (cruise {speed:g} m/s / sensor "
        f"{rate:g} Hz) over the paper's {PAPER_READING_SPACING_M:g} m"
    )
    return spacing_m / PAPER_READING_SPACING_M, why


def _factor(law: Law, s: float, speed: float, rate: float) -> tuple[float, str]:
    fly = s * PAPER_SPEED_M_S / speed  # s is the paper's lengths' multiplier
    readings = PAPER_RATE_HZ / rate
    if law == "length":
        return s, f"s {s:g}"
    if law == "per_length":
        return 1.0 / s, f"1 / s {s:g}"
    if law == "per_area":
        return 1.0 / s**2, f"1 / s^2, s {s:g}"
    if law == "fly_time":
        return fly, f"s {s:g} / cruise {speed:g} m/s"
    if law == "turn_rate":
        return 1.0 / fly, f"cruise {speed:g} m/s / s {s:g}"
    if law == "readings":
        return readings, f"{PAPER_RATE_HZ:g} / sensor {rate:g} Hz"
    if fly >= readings:  # window
        return fly, f"s {s:g} / cruise {speed:g} m/s"
    return readings, f"as many readings: {PAPER_RATE_HZ:g} / sensor {rate:g} Hz"


def _get(raw: Mapping[str, Any], dotted: str) -> tuple[bool, Mapping[str, Any] | None]:
    """Whether the file gives ``dotted``, and the mapping that would hold it."""
    node: Any = raw
    *parents, leaf = dotted.split(".")
    for part in parents:
        if not isinstance(node, Mapping):
            return True, None  # not a mapping: validation's to report, nothing to fill
        if part not in node:
            return False, None
        node = node[part]  # a section given as null is given: validation's to report
    if not isinstance(node, Mapping):
        return True, None
    return leaf in node, node


def _put(raw: dict[str, Any], dotted: str, value: float) -> None:
    node = raw
    *parents, leaf = dotted.split(".")
    for part in parents:
        node = node.setdefault(part, {})
    node[leaf] = value


def derive_defaults(
    raw: Mapping[str, Any],
    default_of: Callable[[str], float],
    *,
    laws: Mapping[str, Law] = LAWS,
) -> tuple[dict[str, Any], list[Derived]]:
    """A copy of ``raw`` with every scaled default the file leaves out filled in.

    ``default_of(key)`` is the model's paper-scale default of a dotted key.
    At ``s`` 1, 1 m/s and 5 Hz every factor is 1 and nothing is filled in.
    Returns the filled mapping and what was chosen, in ``laws``' order; a
    mapping whose facts cannot be read (validation will name the key) comes
    back as it was.
    """
    scale = mission_scale(raw)
    facts = _facts(raw)
    if scale is None or facts is None:
        return dict(raw), []
    s, why = scale
    if why.startswith("the paper's scale"):
        return dict(raw), []
    speed, rate = facts
    filled = copy.deepcopy(dict(raw))
    derived: list[Derived] = []
    for key, law in laws.items():
        given, _ = _get(raw, key)
        if given:
            continue
        factor, why = _factor(law, s, speed, rate)
        if factor == 1.0:
            continue
        base = default_of(key)
        value = base * factor
        _put(filled, key, value)
        derived.append(Derived(key, value, f"{why} x {base:g}"))
    if isinstance(filled.get("mission"), dict) and "scale_m" not in filled["mission"]:
        filled["mission"]["scale_m"] = s
    return filled, derived


def _times(value: Any, factor: float) -> Any:
    """Every number in ``value`` (a number, or nested lists of them) times ``factor``."""
    if isinstance(value, list | tuple):
        return [_times(v, factor) for v in value]
    if isinstance(value, bool) or not isinstance(value, int | float):
        return value
    return value * factor


def _scale_keys(node: Any, factors: Mapping[str, float]) -> None:
    if isinstance(node, dict):
        for key, factor in factors.items():
            if key in node:
                node[key] = _times(node[key], factor)


def scaled_mission(
    raw: Mapping[str, Any], factor: float, *, cruise_speed_m_s: float, rate_hz: float
) -> dict[str, Any]:
    """The same mission ``factor`` times the size, flown at another speed and sensor rate.

    Every length in the file is multiplied: the start, the reference point,
    the fence, the lawnmower's box, the field (means, covariances, sensing
    radius, a raster's scale and offset; a background per m^2 divided), the
    simulated vehicle's home; so is ``mission.scale_m`` (given, or derived
    from the original's spacing). Keys of the trackers written in the file
    scale by their law at the new speed and rate. The simulated vehicle's
    speed limit follows the cruise speed and its acceleration ``v^2 / s``,
    so that it turns the same curves. Heights are not lengths of the survey
    and stay. What "no tuning across scale" is tested with.

    >>> raw = {"mission": {"start_m": [3.4, 2.0]}, "sim": {"field": {"sensing_radius_m": 0.25}}}
    >>> big = scaled_mission(raw, 100, cruise_speed_m_s=8.0, rate_hz=1.0)
    >>> big["mission"]["start_m"], big["mission"]["scale_m"]
    ([340.0, 200.0], 100.0)
    >>> big["sim"]["field"]["sensing_radius_m"], big["sim"]["vehicle"]["max_speed_horizontal_m_s"]
    (25.0, 12.0)
    """
    out = copy.deepcopy(dict(raw))
    base = mission_scale(raw)
    facts = _facts(raw)
    if base is None or facts is None:
        raise ValueError("the mission's cruise speed, sensor rate or scale_m is not a number")
    old_speed, _ = facts
    mission = out.setdefault("mission", {})
    s = base[0] * factor
    for key, law in LAWS.items():  # the file's own tracker keys, by their laws
        given, node = _get(out, key)
        if given and node is not None and key != "mission.scale_m":
            old, _ = _factor(law, base[0], old_speed, facts[1])
            new, _ = _factor(law, s, cruise_speed_m_s, rate_hz)
            leaf = key.rpartition(".")[2]
            node[leaf] = _times(node[leaf], new / old)  # type: ignore[index]
    _scale_keys(mission, {"start_m": factor, "reference_point_m": factor})
    _scale_keys(mission.get("geofence"), {"center_m": factor, "radius_m": factor})
    _scale_keys(mission.get("geofence"), {"vertices_m": factor})
    lawnmower = mission.get("tracker", {}).get("lawnmower")
    _scale_keys(lawnmower, {"box_m": factor})
    mission["scale_m"] = s
    mission["cruise_speed_m_s"] = cruise_speed_m_s
    out.setdefault("sensor", {})["rate_hz"] = rate_hz
    sim = out.setdefault("sim", {})
    the_field = sim.setdefault("field", {})
    _scale_keys(the_field, {"sensing_radius_m": factor, "truth_spacing_m": factor})
    _scale_keys(the_field, {"background_per_m2": 1.0 / factor**2})
    for component in the_field.get("components", []) or []:
        _scale_keys(component, {"mean_m": factor, "cov_m2": factor**2})
    _scale_keys(the_field.get("raster"), {"scale": factor, "offset_m": factor})
    vehicle = sim.setdefault("vehicle", {})
    speed_ratio = cruise_speed_m_s / old_speed
    defaults = VehicleConfig.model_fields
    limit = vehicle.get("max_speed_horizontal_m_s", defaults["max_speed_horizontal_m_s"].default)
    accel = vehicle.get("max_accel_horizontal_m_s2", defaults["max_accel_horizontal_m_s2"].default)
    vehicle["max_speed_horizontal_m_s"] = limit * speed_ratio
    vehicle["max_accel_horizontal_m_s2"] = accel * speed_ratio**2 / factor
    _scale_keys(vehicle, {"home_m": factor})
    return out
