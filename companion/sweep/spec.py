"""A sweep's spec file: which missions, methods, seeds, starts and overrides to fly.

One YAML file, validated like a mission file (frozen models, unknown keys
rejected, every error naming the file and the field)::

    missions: [../missions/paper-scene*.yaml]   # files or globs, relative to this file
    methods: [contour, adaptive]                # each mission's own if left out
    seeds: 5                                    # sim.field.seed 0..4 (or a list)
    starts: {random: 3, seed: 2017}             # or [[x, y], ...]; the mission's own if left out
    overrides:
      mission.cruise_speed_m_s: [1, 2, 4]      # any mission key, a list to sweep over
    mode: offline                               # or mavlink: each flight its own fake PX4
    timeout_s: 600

>>> spec = SweepSpec.model_validate({"missions": ["m.yaml"], "seeds": 3})
>>> spec.seed_list(), spec.mode, spec.timeout_s
([0, 1, 2], 'offline', 600.0)
>>> SweepSpec.model_validate({"missions": ["m.yaml"], "seeds": [4, 2]}).seed_list()
[4, 2]
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, ValidationError, field_validator

from companion.config import TrackerMethod
from companion.config.base import ConfigError, Frozen, format_validation_error, read_yaml

__all__ = [
    "MavlinkSettings",
    "OfflineSettings",
    "RandomStarts",
    "SweepSpec",
    "load_spec",
    "mission_paths",
]

Mode = Literal["offline", "mavlink"]


class RandomStarts(Frozen):
    """``starts: {random: N}``: N starts drawn as the paper's experiments draw them.

    Each on a ray from the disk field's peak, where the expected reading is a
    uniform ``level_range`` fraction of the peak (``simulation.random_starts``),
    seeded with ``seed`` (plus the mission's index in the sweep's list, so
    every scene has its own starts).
    """

    random: int = Field(gt=0)
    seed: int = 2017
    level_range: tuple[float, float] = (0.3, 0.6)

    @field_validator("level_range")
    @classmethod
    def _fractions(cls, value: tuple[float, float]) -> tuple[float, float]:
        low, high = value
        if not 0.0 < low <= high < 1.0:
            raise ValueError("must be two fractions of the peak, 0 < low <= high < 1")
        return value


class MavlinkSettings(Frozen):
    """``mavlink:``: how each MAVLink flight's fake autopilot runs (lockstep with its companion)."""

    flavour: Literal["px4", "ardupilot"] = "px4"
    speedup: float = Field(default=50.0, gt=0)


class OfflineSettings(Frozen):
    """``offline:``: how an offline flight's readings reach its tracker."""

    command_delay_s: float = Field(default=0.0, ge=0)


def _starts_kind(value: object) -> str:
    return "random" if isinstance(value, dict | RandomStarts) else "list"


# a list of points, or {random: N}: an error names which, as starts.random.seed or starts.list.0
Starts = Annotated[
    Annotated[list[tuple[float, float]], Tag("list")] | Annotated[RandomStarts, Tag("random")],
    Discriminator(_starts_kind),
]


class SweepSpec(Frozen):
    """A whole sweep: the product of its missions, methods, seeds, starts and overrides."""

    missions: list[str] = Field(min_length=1)
    methods: list[TrackerMethod] | None = None
    seeds: list[int] | int | None = None
    starts: Starts | None = None
    overrides: dict[str, list[Any]] = Field(default_factory=dict)
    mode: Mode = "offline"
    mavlink: MavlinkSettings = MavlinkSettings()
    offline: OfflineSettings = OfflineSettings()
    outputs: Literal["files", "summary"] = "files"
    timeout_s: float = Field(default=600.0, gt=0)

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, value: list[int] | int | None) -> list[int] | int | None:
        if isinstance(value, int) and value < 1:
            raise ValueError("a count of seeds must be >= 1 (or give a list)")
        if isinstance(value, list) and (not value or len(set(value)) != len(value)):
            raise ValueError("must be a count or a non-empty list of distinct seeds")
        return value

    @field_validator("starts")
    @classmethod
    def _starts(cls, value: object) -> object:
        if isinstance(value, list) and not value:
            raise ValueError("an empty list of starts flies nothing; leave it out for each own")
        return value

    @field_validator("overrides", mode="before")
    @classmethod
    def _override_lists(cls, value: object) -> object:
        """A scalar is one value; an empty list sweeps over nothing."""
        if not isinstance(value, dict):
            return value
        out = {}
        for key, values in value.items():
            if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
                raise ValueError(f"{key!r}: a key is a dotted path, as mission.cruise_speed_m_s")
            if key.split(".")[-1] == "method" and key.startswith("mission.tracker"):
                raise ValueError(f"{key}: sweep methods with the spec's methods")
            values = values if isinstance(values, list) else [values]
            if not values:
                raise ValueError(f"{key}: an empty list of values sweeps over nothing")
            out[key] = values
        return out

    def seed_list(self) -> list[int] | None:
        """The seeds flown (``sim.field.seed``), or None for each mission's own."""
        if isinstance(self.seeds, int):
            return list(range(self.seeds))
        return self.seeds


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a spec file; :class:`ConfigError` names the file and the field."""
    raw = read_yaml(path)
    try:
        return SweepSpec.model_validate(raw)
    except ValidationError as exc:
        error = format_validation_error(path, exc)
        field = error.field.replace("starts.list.", "starts.").replace("starts.list", "starts")
        raise ConfigError(path, field, error.message) from exc


def mission_paths(spec: SweepSpec, spec_path: str | Path) -> list[Path]:
    """The mission files a spec names, its globs expanded, relative to the spec's folder.

    Each once, in the order given (a glob's matches sorted); a file that is
    not there, or a glob that matches none, is a :class:`ConfigError`.
    """
    here = Path(spec_path).parent
    found: list[Path] = []
    for k, pattern in enumerate(spec.missions):
        where = Path(pattern).expanduser()
        where = where if where.is_absolute() else here / where
        if any(ch in pattern for ch in "*?["):
            anchor = Path(where.anchor) if where.is_absolute() else Path()
            matches = sorted(anchor.glob(str(where.relative_to(anchor))))
            if not matches:
                raise ConfigError(spec_path, f"missions.{k}", f"{pattern!r} matches no file")
        elif where.is_file():
            matches = [where]
        else:
            raise ConfigError(spec_path, f"missions.{k}", f"{pattern!r}: no such file")
        found += [m for m in matches if m.resolve() not in {f.resolve() for f in found}]
    return found
