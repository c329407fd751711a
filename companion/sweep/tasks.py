"""A sweep's tasks: one flight each, a pure function of its inputs, named by their hash.

A :class:`Task` is one mission file (by path, and by the hash of its bytes)
flown with one method, one seed, one start and one value of each override,
offline or through MAVLink. Its ``task_id`` hashes all of that, so the same
inputs are the same task in every run (a resumed sweep skips it, a rerun on
another worker writes the same row) and an edited mission file is a new one.

>>> import dataclasses
>>> t = Task(mission="m.yaml", mission_sha256="ab", scene="s", method="contour", seed=1,
...          start_index=None, start_m=None, overrides=(("mission.cruise_speed_m_s", 2),))
>>> u = dataclasses.replace(t, mission="elsewhere/m.yaml")
>>> t.task_id == u.task_id, t.task_id == dataclasses.replace(t, seed=2).task_id, len(t.task_id)
(True, False, 16)
>>> t.row()["mission.cruise_speed_m_s"], t.row()["start_x_m"]
(2, None)
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.config import ConfigError, MissionFile, load_mission, read_yaml
from companion.sweep.spec import RandomStarts, SweepSpec, mission_paths

__all__ = ["Task", "build_mission", "expand_tasks", "set_dotted"]


@dataclass(frozen=True)
class Task:
    """One flight of a sweep. Every field is an input; ``params`` are a benchmark's own.

    ``overrides`` and ``params`` are (key, value) pairs, values JSON-able.
    """

    mission: str  # the mission file, as the worker reads it
    mission_sha256: str
    scene: str  # the mission's name
    method: str
    seed: int | None  # sim.field.seed; None: the mission's own
    start_index: int | None  # which of the spec's starts; None: the mission's own
    start_m: tuple[float, float] | None
    overrides: tuple[tuple[str, Any], ...] = ()
    mode: str = "offline"
    flavour: str = "px4"  # mavlink only
    command_delay_s: float = 0.0  # offline only
    params: tuple[tuple[str, Any], ...] = ()
    task_id: str = field(init=False)

    def __post_init__(self) -> None:
        inputs = {k: v for k, v in self.__dict__.items() if k not in ("task_id", "mission")}
        text = json.dumps(inputs, sort_keys=True, default=list)
        object.__setattr__(self, "task_id", hashlib.sha256(text.encode()).hexdigest()[:16])

    @classmethod
    def of_mission(cls, path: str | Path, method: str, **inputs: Any) -> Task:
        """A task of the mission file at ``path``: its bytes hashed, its name its scene."""
        mission = load_mission(path)
        sha = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        defaults: dict[str, Any] = {"seed": None, "start_index": None, "start_m": None}
        return cls(
            mission=str(path),
            mission_sha256=sha,
            scene=mission.name or Path(path).stem,
            method=method,
            **{**defaults, **inputs},
        )

    def row(self) -> dict[str, Any]:
        """The task's columns in the results table (an override's list value as JSON)."""
        x, y = self.start_m if self.start_m is not None else (None, None)
        out: dict[str, Any] = {
            "task_id": self.task_id,
            "scene": self.scene,
            "mission": self.mission,
            "method": self.method,
            "seed": self.seed,
            "start_index": self.start_index,
            "start_x_m": x,
            "start_y_m": y,
            "mode": self.mode,
        }
        for key, value in (*self.overrides, *self.params):
            out[key] = json.dumps(value) if isinstance(value, list | dict) else value
        return out

    def cell(self) -> tuple[Any, ...]:
        """What a summary cell groups by: scene, method and the override values."""
        return (self.scene, self.method, *(v for _, v in self.overrides))


def set_dotted(data: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    """``data`` with ``a.b.c`` set to ``value`` (missing mappings made), a deep copy.

    >>> set_dotted({"mission": {"x": 1}}, "mission.tracker.kp", 2)
    {'mission': {'x': 1, 'tracker': {'kp': 2}}}
    """
    out = copy.deepcopy(data)
    here = out
    *parents, last = key.split(".")
    for part in parents:
        if not isinstance(here.get(part), dict):
            here[part] = {}
        here = here[part]
    here[last] = copy.deepcopy(value)
    return out


def build_mission(task: Task) -> MissionFile:
    """The task's mission: its file with the method, seed, start and overrides set, validated."""
    raw = read_yaml(task.mission)
    raw = set_dotted(raw, "mission.tracker.method", task.method)
    if task.seed is not None:
        raw = set_dotted(raw, "sim.field.seed", task.seed)
    if task.start_m is not None:
        raw = set_dotted(raw, "mission.start_m", list(task.start_m))
    for key, value in task.overrides:
        raw = set_dotted(raw, key, value)
    return load_mission(task.mission, raw)


def expand_tasks(spec: SweepSpec, spec_path: str | Path) -> list[Task]:
    """Every task of a spec, in a stable order; each one's mission validated now.

    A task whose mission would not load is the spec's error, naming the spec
    file, the key that made it (an override, a method) and the mission's own
    complaint: nothing is flown.
    """
    tasks: list[Task] = []
    keys = list(spec.overrides)
    for k, path in enumerate(mission_paths(spec, spec_path)):
        base = load_mission(path)
        sha = hashlib.sha256(path.read_bytes()).hexdigest()
        methods = spec.methods or [base.mission.tracker.method]
        given = spec.seed_list()
        seeds: list[int | None] = [None] if given is None else [*given]
        starts = _starts(spec, spec_path, base, k)
        for method, seed, (index, start), values in itertools.product(
            methods, seeds, starts, itertools.product(*spec.overrides.values())
        ):
            task = Task(
                mission=str(path),
                mission_sha256=sha,
                scene=base.name or path.stem,
                method=method,
                seed=seed,
                start_index=index,
                start_m=start,
                overrides=tuple(zip(keys, values, strict=True)),
                mode=spec.mode,
                flavour=spec.mavlink.flavour,
                command_delay_s=spec.offline.command_delay_s,
            )
            _validate(task, spec_path)
            tasks.append(task)
    return tasks


def _validate(task: Task, spec_path: str | Path) -> None:
    try:
        build_mission(task)
    except ConfigError as exc:
        made = ", ".join(f"{k}={v!r}" for k, v in task.overrides) or f"method {task.method}"
        field = next((f"overrides.{k}" for k, _ in task.overrides if exc.field.startswith(k)), "")
        raise ConfigError(
            spec_path,
            field or "missions",
            f"{task.mission} with {made}: {exc.field}: {exc.message}",
        ) from exc


def _starts(
    spec: SweepSpec, spec_path: str | Path, base: MissionFile, k: int
) -> list[tuple[int | None, tuple[float, float] | None]]:
    """(index, start) pairs of one mission: the spec's list, its random draw, or its own."""
    if spec.starts is None:
        return [(None, None)]
    if isinstance(spec.starts, RandomStarts):
        from companion.simulation import mission_field, random_starts
        from fakeautopilot.field import RadiationField

        the_field = mission_field(base)
        if not isinstance(the_field, RadiationField):
            raise ConfigError(
                spec_path,
                "starts.random",
                f"{base.name}: random starts need the paper's disk field, not an aerial one",
            )
        draw = random_starts(
            the_field,
            spec.starts.random,
            np.random.default_rng(spec.starts.seed + k),
            level_range=spec.starts.level_range,
        )
        return list(enumerate(draw))
    return [(i, (float(x), float(y))) for i, (x, y) in enumerate(spec.starts)]
