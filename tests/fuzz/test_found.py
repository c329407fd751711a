"""Regressions: each crash the fuzzing found, kept as the case that found it."""

from __future__ import annotations

import json
from pathlib import Path

import flight_cases
import pytest
from mission_cases import MISSIONS

from companion.config import ConfigError
from companion.flight import replay_record


def _with_measurement(tmp_path: Path, **fields: object) -> Path:
    lines = [json.loads(line) for line in flight_cases.LINES]
    k = next(i for i, r in enumerate(lines) if r.get("kind") == "measurement")
    lines[k].update(fields)
    path = tmp_path / "flight.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in lines))
    return path


@pytest.mark.parametrize(
    "fields",
    [
        {"value": float("nan")},  # the EKF's matrices went NaN: scipy's inv raised
        {"xy_m": [float("inf"), 0.0]},
        {"xy_m": [1e308, 1e308]},  # finite, but its square overflows in the filter
        {"value": 1e300},  # above sensor.valid_range: the intake never takes it
        {"t": float("nan")},
    ],
)
def test_a_measurement_no_flight_could_record_is_refused_by_record(
    tmp_path: Path, fields: dict[str, object]
) -> None:
    path = _with_measurement(tmp_path, **fields)
    with pytest.raises(ConfigError, match=r"flight\.jsonl: record \d+: a measurement with") as info:
        replay_record(path)
    assert str(info.value).startswith(f"{path}: ")


def test_the_undamaged_base_record_replays(tmp_path: Path) -> None:
    path = tmp_path / "flight.jsonl"
    path.write_bytes(b"".join(flight_cases.LINES))
    summary = replay_record(path).summary
    assert summary["samples"] == 101 and summary["outcome"] == "done"


def test_a_scaled_mission_with_a_null_section_is_refused_naming_it(tmp_path: Path) -> None:
    """derive_defaults filled the survey's scaled defaults into ``mission: null``: TypeError."""
    import yaml

    from companion.config import load_mission

    doc = yaml.safe_load((MISSIONS / "field-eanr.yaml").read_text())
    for section in ("mission", "tracker"):
        broken = dict(doc)
        if section == "mission":
            broken["mission"] = None
        else:
            broken["mission"] = {**doc["mission"], "tracker": None}
        path = tmp_path / f"{section}.yaml"
        path.write_text(yaml.safe_dump(broken))
        with pytest.raises(ConfigError, match="Input should be a valid dictionary") as info:
            load_mission(path)
        assert str(info.value).startswith(f"{path}: mission")


def test_a_yaml_escape_past_unicode_is_not_valid_yaml(tmp_path: Path) -> None:
    """PyYAML raises a bare ValueError (chr() arg not in range) for ``"\\U0011FFFF"``."""
    from companion.config import load_mission

    path = tmp_path / "m.yaml"
    path.write_text('name: "\\U0011FFFF"\nmission: {start_m: [0, 0]}\n')
    with pytest.raises(ConfigError, match="not valid YAML: chr"):
        load_mission(path)
