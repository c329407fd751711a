"""Mission files: YAML in, frozen validated models out.

One file describes a survey: the local frame's ``origin``, the ``sensor`` on
MAVLink, the ``mission`` (threshold, tracker and its gains, speeds, budget)
and, for the simulator only, ``sim`` (the field, the vehicle, the faults).
Defaults live here, in the models, and nowhere else; a file holding only the
keys of ``docs/missions.md``'s minimal example is a complete mission.

Errors name the file and the dotted field::

    missions/x.yaml: mission.tracker.kp_m: Input should be greater than 0

>>> mission = MissionFile.model_validate({"mission": {"start_m": [3.0, 2.0]}})
>>> mission.mission.tracker.method
'contour'
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from matplotlib.path import Path as PolygonPath
from pydantic import (
    BaseModel,
    Field,
    ModelWrapValidatorHandler,
    PrivateAttr,
    ValidationError,
    model_validator,
)

from companion.config.base import (
    Frozen,
    NonNegative,
    Positive,
    Vec2,
    format_validation_error,
    read_yaml,
)
from companion.config.dose import at_nominal_height, count_rate_at_height, to_uSv_h
from companion.config.link import LinkConfig
from companion.config.scale import Derived, derive_defaults, mission_scale
from companion.config.sim import SimConfig, check_detector, mission_context
from companion.config.vehicle import Origin, SensorConfig

__all__ = [
    "COUNT_FLOOR",
    "AcquireConfig",
    "AltitudeLimits",
    "CircleFence",
    "ContourConfig",
    "DoseThreshold",
    "EkfConfig",
    "EstimatorConfig",
    "FailsafeConfig",
    "Interpolation",
    "LawnmowerConfig",
    "MissionConfig",
    "MissionFile",
    "PolygonFence",
    "Steering",
    "TrackerConfig",
    "TrackerMethod",
    "load_mission",
    "paper_default",
]

COUNT_FLOOR = 1.0  # readings are counts, floored here before their log: u = ln max(z, 1)
TrackerMethod = Literal["deterministic", "adaptive", "adaptive_ekf", "contour", "lawnmower"]
Steering = Literal["intercept", "pursuit"]  # the contour follower's guidance laws
Interpolation = Literal["kriging", "linear", "cubic"]  # the lawnmower's map of its readings


class EkfConfig(Frozen):
    """Noise model of the reading filter (``adaptive_ekf``); see docs/algorithm.md."""

    reading_var_per_count: Positive = 1.0  # R = this * max(z, 1) [counts^2]: Poisson-like
    process_std_per_m: NonNegative = 0.4  # z drifts by this fraction of beta per metre flown
    gradient_std_per_m: NonNegative = 0.05  # dz/drho random walk [beta/m per m flown]
    initial_gradient_per_m: float = -1.0  # dz/drho prior [beta/m]: the field falls outward


class ContourConfig(Frozen):
    """The Cartesian contour follower (``contour``); see docs/contour.md."""

    steering: Steering = "intercept"  # the guidance law (docs/contour.md)
    lookahead_m: Positive = 1.0  # target this far ahead of the vehicle along the heading
    approach_length_m: Positive = 0.2  # L_c: heading offset atan(d / L_c) for cross-track d
    max_turn_rate_rad_s: Positive = 3.0  # the commanded heading turns at most this fast
    fit_window_s: Positive = 0.8  # the local value/gradient fit uses readings this recent
    tangent_window_m: NonNegative = 1.0  # the tangent: from the boundary points this far back
    pursuit_lookahead_m: Positive = 0.6  # pursuit: head for the local boundary this far on ...
    pursuit_predict_s: NonNegative = 0.3  # ... from where the vehicle will be this much later
    gp_length_m: Positive = 0.9  # length scale of the Gaussian process on ln z (estimation)
    max_shift_m: Positive = 0.6  # a reading further than this from the level set is not placed
    probe_radius_m: Positive = 0.3  # first, a circle this big around x0 to find the gradient
    search_max_m: Positive = 10.0  # threshold given: climb/descend the gradient this far at most
    lost_after_m: Positive = 20.0  # the loop's readings this long on one side of beta: status lost
    closure_radius_m: Positive = 0.5  # closed once back this near the first boundary point ...
    closure_away_m: Positive = 0.6  # ... having first been at least this far from it
    closure_retries: Annotated[int, Field(ge=0)] = 2  # closures failing their checks flown past
    band_sigmas: Positive = 2.0  # the band is +/- this many standard deviations
    second_look: bool = True  # after closing, re-fly the stretches whose band is widest ...
    second_look_min_band_ratio: NonNegative = 2.5  # ... if this x the median band, or
    second_look_check_ratio: NonNegative = 1.2  # this x, where the estimate passes its checks,
    second_look_check_count: Annotated[int, Field(ge=0)] = 1  # for this many of the looks
    second_look_max_narrowing: Annotated[float, Field(gt=0, le=1)] = 0.5  # a look not at the
    # check ratio is flown only where the field model expects its stretch's band to end at
    # most this fraction of what it is (a stretch wide because the field is flat stays wide)
    second_look_length_m: Positive = 1.0  # the band is averaged over stretches this long
    second_look_lead_m: NonNegative = 0.8  # a second look joins the boundary this far before
    second_look_speed_fraction: Annotated[float, Field(gt=0, le=1)] = 0.5  # of cruise speed
    second_look_offset_m: NonNegative = 0.06  # a second look rides this far outside the boundary
    second_look_max_fraction: NonNegative = 1.5  # of the loop's length: longest second look
    second_look_count: Annotated[int, Field(ge=0)] = 2  # at most this many second looks
    ground_survey: bool = True  # a dose-rate threshold through a calibrated detector: once
    # closed, fly offset rings round the line seen and hand over the ground model's line
    max_path_m: Positive = 300.0  # budget: status budget_exhausted past this path ...
    max_time_s: Positive = 900.0  # ... or this time since the first reading


class LawnmowerConfig(Frozen):
    """The boustrophedon survey baseline (``lawnmower``)."""

    box_m: tuple[Vec2, Vec2] = ((-2.0, -1.0), (5.0, 6.0))  # [[x_min, y_min], [x_max, y_max]]
    line_spacing_m: Positive = 0.5  # distance between survey lines (along x)
    waypoint_tolerance_m: Positive = 0.15  # a line's end counts as reached this near
    grid_spacing_m: Positive = 0.05  # the interpolation grid of the readings
    interpolation: Interpolation = "kriging"  # a GP on ln z, or scipy griddata's
    kriging_length_m: Positive = 0.9  # kriging: the GP's length scale
    band_sigmas: Positive = 2.0  # kriging: the band is +/- this many standard deviations
    max_path_m: Positive = 2000.0  # budget: status budget_exhausted past this path
    max_time_s: Positive = 3600.0  # ... or this time since the first reading

    @model_validator(mode="after")
    def _box(self) -> LawnmowerConfig:
        (x0, y0), (x1, y1) = self.box_m
        if not (x0 < x1 and y0 < y1):
            raise ValueError("box_m must be [[x_min, y_min], [x_max, y_max]] with min < max")
        return self


class TrackerConfig(Frozen):
    """The boundary tracker: the paper's polar PID (eqs. (10)-(14)) or one of ours."""

    method: TrackerMethod = "contour"
    kp_m: Positive = 0.6  # eq. (10): metres of radius per unit normalised error
    ki_m: NonNegative = 0.02
    kd_m: NonNegative = 0.1
    delta_theta0_rad: Positive = 0.15  # initial angular increment, same for all variants
    delta_theta_min_rad: Positive = 0.03
    delta_theta_max_rad: Positive = 0.3
    adapt_gain: NonNegative = 30.0  # eq. (13) gain; the paper's is 1 (see docs)
    max_arc_step_m: Positive = 0.1  # adaptive variants: delta_theta <= this / rho
    max_radial_step_m: Positive = 0.5  # clamp on |delta rho| per step
    min_radius_m: Positive = 0.05
    max_steps: int = Field(default=1500, ge=10)  # budget: the loop ends with a status
    ekf: EkfConfig = EkfConfig()
    contour: ContourConfig = ContourConfig()
    lawnmower: LawnmowerConfig = LawnmowerConfig()

    @property
    def label(self) -> str:
        """The method as a crew reads it: ``contour (pursuit)`` when not the default law.

        >>> TrackerConfig(contour=ContourConfig(steering="pursuit")).label
        'contour (pursuit)'
        """
        if self.method == "contour" and self.contour.steering != "intercept":
            return f"contour ({self.contour.steering})"
        return self.method

    @model_validator(mode="after")
    def _ordered(self) -> TrackerConfig:
        if not self.delta_theta_min_rad <= self.delta_theta0_rad <= self.delta_theta_max_rad:
            raise ValueError("need delta_theta_min_rad <= delta_theta0_rad <= delta_theta_max_rad")
        return self


class AcquireConfig(Frozen):
    """How the vehicle finds O_ref, a point inside the region, from the start."""

    probe_radius_m: Positive = 0.3  # probes on a circle this big around the current point
    probes: int = Field(default=6, ge=3, le=32)
    margin: NonNegative = 1.5  # stop climbing once a probe reads beta * (1 + margin)
    max_climb_m: Positive = 6.0  # give up (status NO_REGION) after flying this far


class EstimatorConfig(Frozen):
    """The smooth closed boundary fitted to the explored points."""

    method: Literal["periodic", "polynomial"] = "periodic"
    polynomial_degree: int = Field(default=4, ge=1, le=12)  # the paper's order 4
    max_harmonics: int = Field(default=24, ge=2, le=200)
    resample_points: int = Field(default=400, ge=16)


class CircleFence(Frozen):
    """A circular geofence in the local frame."""

    kind: Literal["circle"] = "circle"
    center_m: Vec2 = (0.0, 0.0)
    radius_m: Positive = 50.0

    def contains(self, xy_m: Vec2) -> bool:
        """Whether ``xy_m`` is inside the fence (on it counts as inside)."""
        return math.dist(xy_m, self.center_m) <= self.radius_m


class PolygonFence(Frozen):
    """A polygonal geofence in the local frame (vertices in order, not repeated)."""

    kind: Literal["polygon"]
    vertices_m: tuple[Vec2, ...] = Field(min_length=3)

    def contains(self, xy_m: Vec2) -> bool:
        """Whether ``xy_m`` is inside the fence."""
        return bool(PolygonPath(self.vertices_m, closed=False).contains_point(xy_m))


class AltitudeLimits(Frozen):
    """Heights above home the companion never commands outside of [m]."""

    min_m: NonNegative = 1.0
    max_m: Positive = 120.0

    @model_validator(mode="after")
    def _ordered(self) -> AltitudeLimits:
        if not self.min_m < self.max_m:
            raise ValueError("need min_m < max_m")
        return self


class FailsafeConfig(Frozen):
    """What the companion does when something goes wrong (see docs/architecture.md)."""

    resume_after_takeover: bool = False  # the pilot may hand back by switching mode again
    handback_wait_s: Positive = 600.0  # wait this long for the pilot to hand over or back
    link_timeout_s: Positive = 3.0  # autopilot silent this long: stop streaming, wait
    link_wait_s: Positive = 60.0  # ... and abort if the link is not back after this
    sensor_timeout_s: Positive = 3.0  # sensor silent this long: hold position
    sensor_hold_s: Positive = 10.0  # ... then abort and return if it stays silent
    battery_reserve_fraction: Annotated[float, Field(ge=0, le=1)] = 0.25  # return below this
    # land for a battery swap when the loop left and the way home would spend the reserve
    # (then `companion fly ... --resume DIR` flies on from there)
    battery_swap: bool = True


class DoseThreshold(Frozen):
    """The threshold the crew means: a dose rate 1 m above ground, ``{value: 0.23, units: uSv/h}``.

    The tracker follows counts: the threshold becomes the rate the calibrated
    detector reads at the mission's altitude over ground at this dose rate
    (``companion.config.dose.count_rate_at_height``; the ground taken as
    level with home). Needs ``sensor.calibration``.
    """

    value: Positive
    units: str = "uSv/h"

    @model_validator(mode="after")
    def _dose_rate(self) -> DoseThreshold:
        to_uSv_h(self.value, self.units)  # ValueError names the units it knows
        return self

    @property
    def uSv_h(self) -> float:
        return to_uSv_h(self.value, self.units)

    def __str__(self) -> str:
        return f"{self.value:g} {self.units}"


class MissionConfig(Frozen):
    """The ``mission`` section."""

    start_m: Vec2  # the paper's x0, local east/north [m]
    scale_m: Positive | None = None  # every default length follows it (companion.config.scale)
    # beta in the sensor's units, z(x0) as in the paper, or a dose rate on the ground
    threshold: float | Literal["start"] | DoseThreshold = "start"
    reference_point_m: Vec2 | None = None  # O_ref; found in flight when absent
    tracker: TrackerConfig = TrackerConfig()
    acquire: AcquireConfig = AcquireConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    altitude_m: Positive = 5.0  # above home
    # the planned height (companion check): the ground's line wanted to this [m] ...
    ground_accuracy_m: Positive | None = None
    min_altitude_m: Positive | None = None  # ... never planned below this: obstacle clearance
    cruise_speed_m_s: Positive = 1.0
    sample_dwell_s: NonNegative = 0.4  # step mode: time spent measuring at each target
    time_budget_s: Positive = 1200.0
    takeoff: Literal["auto", "manual"] = "auto"  # manual: the pilot flies up and hands over
    return_action: Literal["rtl", "land"] = "rtl"  # at the end: return to launch, or land here
    setpoint_rate_hz: Annotated[float, Field(ge=5, le=50)] = 10.0  # PX4 offboard needs >= 2 Hz
    setpoint_frame: Literal["global", "local"] = "global"
    settle_tolerance_m: Positive = 0.1  # step mode: close enough to a target to measure
    geofence: CircleFence | PolygonFence | None = None
    altitude_limits: AltitudeLimits = AltitudeLimits()
    failsafes: FailsafeConfig = FailsafeConfig()

    @property
    def band_sigmas(self) -> float:
        """The band's half-width in standard deviations, for the trackers that have one."""
        if self.tracker.method == "lawnmower":
            return self.tracker.lawnmower.band_sigmas
        return self.tracker.contour.band_sigmas

    @model_validator(mode="after")
    def _consistent(self) -> MissionConfig:
        if isinstance(self.threshold, float) and self.threshold <= 0:
            raise ValueError("threshold must be > 0 or 'start'")
        if isinstance(self.threshold, float) and _logs(self) and self.threshold <= COUNT_FLOOR:
            raise ValueError(_at_floor(self, self.threshold))
        if self.geofence is not None:
            fence = self.geofence
            for name, xy in (
                ("start_m", self.start_m),
                ("reference_point_m", self.reference_point_m),
            ):
                if xy is not None and not fence.contains(xy):
                    raise ValueError(f"{name} {tuple(xy)} is outside the geofence")
        limits = self.altitude_limits
        if self.min_altitude_m is not None:
            if self.altitude_m < self.min_altitude_m:
                raise ValueError(
                    f"altitude_m {self.altitude_m:g} is under min_altitude_m "
                    f"{self.min_altitude_m:g} (the obstacle clearance)"
                )
            if not limits.min_m <= self.min_altitude_m <= limits.max_m:
                raise ValueError(
                    f"min_altitude_m {self.min_altitude_m:g} is outside altitude_limits "
                    f"[{limits.min_m:g}, {limits.max_m:g}]"
                )
        if not limits.min_m <= self.altitude_m <= limits.max_m:
            raise ValueError(
                f"altitude_m {self.altitude_m:g} is outside altitude_limits "
                f"[{limits.min_m:g}, {limits.max_m:g}]"
            )
        return self


def _logs(mission: MissionConfig) -> bool:
    """Whether the mission's tracker models ln counts (and so floors them)."""
    return mission.tracker.method == "contour" or (
        mission.tracker.method == "lawnmower"
        and mission.tracker.lawnmower.interpolation == "kriging"
    )


def _at_floor(mission: MissionConfig, beta: float) -> str:
    who = "contour follower" if mission.tracker.method == "contour" else "lawnmower's kriging"
    return (
        f"threshold {beta:g} is at or under {COUNT_FLOOR:g} count, where the {who}'s field "
        "model of ln counts floors every reading: no boundary to follow there"
    )


class MissionFile(Frozen):
    """A whole mission file.

    Before validation, the defaults that are lengths, times and budgets are
    sized to the mission (:mod:`companion.config.scale`); a key the file
    gives is kept.
    """

    name: str | None = None  # what the crew calls the survey; the file's name if not given
    origin: Origin = Origin(lat_deg=36.4440, lon_deg=136.5930, alt_m=0.0)
    sensor: SensorConfig = SensorConfig()
    mission: MissionConfig
    sim: SimConfig = SimConfig()
    link: LinkConfig = LinkConfig()

    @model_validator(mode="after")
    def _threshold_readable(self) -> MissionFile:
        check_detector(self.sensor, self.sim)
        threshold = self.mission.threshold
        if isinstance(threshold, DoseThreshold) and self.sensor.calibration is None:
            raise ValueError(
                f"mission.threshold: a dose rate ({threshold}) needs sensor.calibration, the "
                "detector's counts per uSv/h, to become the counts the tracker follows"
            )
        if self.mission.ground_accuracy_m is not None and not isinstance(threshold, DoseThreshold):
            raise ValueError(
                "mission.ground_accuracy_m: the ground's line needs a dose-rate threshold "
                "(mission.threshold: {value: 0.23, units: uSv/h}) read through "
                "sensor.calibration; this threshold is the readings' own"
            )
        beta = self.beta()
        if beta is not None and _logs(self.mission) and beta <= COUNT_FLOOR:
            raise ValueError(_at_floor(self.mission, beta))
        return self

    def beta(self) -> float | None:
        """The tracker's threshold in the sensor's units; None for z(x0) (``start``).

        >>> raw = {"sensor": {"calibration": {}}, "mission": {"start_m": [0, 0],
        ...        "altitude_m": 30, "threshold": {"value": 0.23, "units": "uSv/h"}}}
        >>> round(MissionFile.model_validate(raw).beta(), 1)
        94.6
        """
        threshold = self.mission.threshold
        if threshold == "start":
            return None
        if isinstance(threshold, DoseThreshold):
            assert self.sensor.calibration is not None  # validated
            return count_rate_at_height(
                threshold.uSv_h, self.mission.altitude_m, self.sensor.calibration
            )
        return float(threshold)

    def at_altitude(self, value: float, height_m: float | None) -> float:
        """A reading taken ``height_m`` above home, as read at ``mission.altitude_m``.

        The height correction of :func:`~companion.config.dose.at_nominal_height`,
        for a dose-rate threshold, whose ``beta`` is the reading at the
        mission's altitude; a threshold in counts, no height known, a height
        less than half or more than twice the altitude (the take-off, or an
        altitude the autopilot does not hold), or ``height_correction: false``
        leave the reading as it was read.
        """
        calibration = self.sensor.calibration
        nominal_m = self.mission.altitude_m
        if (
            not isinstance(self.mission.threshold, DoseThreshold)
            or calibration is None
            or not calibration.height_correction
            or height_m is None
            or not math.isfinite(height_m)
            or not 0.5 * nominal_m <= height_m <= 2.0 * nominal_m
            or abs(height_m - nominal_m) < 1e-3  # MAVLink's millimetre: at the altitude
        ):
            return value
        return at_nominal_height(value, height_m, nominal_m, calibration)

    _derived: tuple[Derived, ...] = PrivateAttr(default=())
    _scale_why: str = PrivateAttr(default="")

    @model_validator(mode="wrap")
    @classmethod
    def _scaled_defaults(cls, data: Any, handler: ModelWrapValidatorHandler[MissionFile]) -> Any:
        if not isinstance(data, dict):
            return handler(data)
        filled, derived = derive_defaults(data, paper_default)
        mission = handler(filled)
        scale = mission_scale(data)
        mission._derived = tuple(derived)
        mission._scale_why = "" if scale is None else scale[1]
        return mission

    @property
    def derived(self) -> tuple[Derived, ...]:
        """The defaults this mission's scale chose (key, value, why); none at the paper's."""
        return self._derived

    @property
    def scale_why(self) -> str:
        """Where ``mission.scale_m`` came from, for ``companion check``."""
        return self._scale_why

    def with_overrides(
        self, *, method: TrackerMethod | None = None, seed: int | None = None
    ) -> MissionFile:
        """The same mission with the CLI's ``--method`` and ``--seed`` applied."""
        mission = self.mission
        if method is not None:
            tracker = mission.tracker.model_copy(update={"method": method})
            mission = mission.model_copy(update={"tracker": tracker})
        sim = self.sim
        if seed is not None:
            sim = sim.model_copy(update={"field": sim.field.model_copy(update={"seed": seed})})
        return self.model_copy(update={"mission": mission, "sim": sim})


def load_mission(path: str | Path, data: dict[str, Any] | None = None) -> MissionFile:
    """Load and validate a mission file; :class:`ConfigError` names file and field."""
    raw = read_yaml(path) if data is None else data
    if isinstance(raw, dict) and "name" not in raw:
        raw = {"name": Path(path).stem, **raw}
    try:
        return MissionFile.model_validate(raw, context=mission_context(path))
    except ValidationError as exc:
        raise format_validation_error(path, exc) from exc


_SECTIONS: dict[str, type[BaseModel]] = {
    "mission": MissionConfig,
    "mission.acquire": AcquireConfig,
    "mission.tracker": TrackerConfig,
    "mission.tracker.ekf": EkfConfig,
    "mission.tracker.contour": ContourConfig,
    "mission.tracker.lawnmower": LawnmowerConfig,
}


def paper_default(dotted: str) -> float:
    """The model's default of a dotted key (``mission.tracker.contour.lookahead_m``).

    >>> paper_default("mission.tracker.contour.lookahead_m")
    1.0
    """
    section, _, key = dotted.rpartition(".")
    default = _SECTIONS[section].model_fields[key].default
    return float(default)
