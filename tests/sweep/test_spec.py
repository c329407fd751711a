"""The spec file: its tasks, their ids, and a wrong spec named by file and field (exit 2)."""

from __future__ import annotations

import pytest
from sweepkit import MISSIONS, tasks_of, write_spec

from companion.cli import main
from companion.config import ConfigError
from companion.sweep import build_mission, expand_tasks, load_spec


def test_the_product_of_methods_seeds_starts_and_overrides(tmp_path):
    tasks = tasks_of(
        tmp_path,
        methods=["contour", "adaptive"],
        seeds=3,
        starts=[[1.0, 0.5], [0.0, 1.2]],
        overrides={"mission.cruise_speed_m_s": [1, 2, 4]},
    )
    assert len(tasks) == 2 * 3 * 2 * 3
    assert len({t.task_id for t in tasks}) == len(tasks)
    one = next(t for t in tasks if t.method == "adaptive" and t.seed == 2 and t.start_index == 1)
    mission = build_mission(one)
    assert mission.mission.tracker.method == "adaptive"
    assert mission.sim.field.seed == 2
    assert mission.mission.start_m == (0.0, 1.2)
    assert mission.mission.cruise_speed_m_s == dict(one.overrides)["mission.cruise_speed_m_s"]


def test_a_task_id_is_its_inputs_and_the_mission_file_s_bytes(tmp_path):
    first = tasks_of(tmp_path / "a", seeds=[1, 2])
    again = tasks_of(tmp_path / "b", seeds=[2, 1])
    assert {t.task_id for t in first} == {t.task_id for t in again}
    edited = tmp_path / "m.yaml"
    edited.write_text((MISSIONS / "paper-scene2.yaml").read_text() + "\n# edited\n")
    changed = tasks_of(tmp_path / "c", seeds=[1, 2], missions=[str(edited)])
    assert not {t.task_id for t in changed} & {t.task_id for t in first}


def test_globs_are_relative_to_the_spec_and_each_file_comes_once(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(f"missions: ['{MISSIONS}/paper-scene*.yaml', '{MISSIONS}/paper-scene2.yaml']\n")
    scenes = [t.scene for t in expand_tasks(load_spec(path), path)]
    assert len(scenes) == 3 and len(set(scenes)) == 3


def test_random_starts_are_the_paper_s_draw(tmp_path):
    tasks = tasks_of(tmp_path, starts={"random": 4, "seed": 7})
    starts = [t.start_m for t in tasks]
    assert len(set(starts)) == 4
    assert starts == [
        t.start_m for t in tasks_of(tmp_path / "again", starts={"random": 4, "seed": 7})
    ]


@pytest.mark.parametrize(
    ("keys", "field", "words"),
    [
        ({"mode": "sitl"}, "mode", "offline"),
        ({"seeds": 0}, "seeds", ">= 1"),
        ({"methods": ["spiral"]}, "methods.0", "contour"),
        ({"missions": ["nothing-*.yaml"]}, "missions.0", "matches no file"),
        ({"missions": ["gone.yaml"]}, "missions.0", "no such file"),
        (
            {"overrides": {"mission.cruise_speed_m_s": [1, -2]}},
            "overrides.mission.cruise_speed_m_s",
            "greater than 0",
        ),
        (
            {"overrides": {"mission.no_such_key": [1]}},
            "overrides.mission.no_such_key",
            "unknown key",
        ),
        ({"overrides": {"mission.cruise_speed_m_s": []}}, "overrides", "empty list"),
        ({"timeout": 5}, "timeout", "unknown key"),
        ({"starts": {"random": 2, "level_range": [0.7, 0.2]}}, "starts", "fractions"),
    ],
)
def test_a_wrong_spec_names_the_file_and_the_field(tmp_path, keys, field, words):
    path = write_spec(tmp_path, **keys)
    with pytest.raises(ConfigError) as caught:
        expand_tasks(load_spec(path), path)
    assert caught.value.path == str(path)
    assert caught.value.field.startswith(field), caught.value
    assert words in str(caught.value)


def test_the_command_exits_2_on_a_wrong_spec_without_a_traceback(tmp_path, capsys):
    path = write_spec(tmp_path, overrides={"mission.cruise_speed_m_s": [0]})
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: overrides.mission.cruise_speed_m_s: ")
    assert "Traceback" not in err
    assert not (tmp_path / "out" / "results.jsonl").exists()


def test_the_command_refuses_workers_below_one(tmp_path, capsys):
    path = write_spec(tmp_path)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_docs_sweeps_md_holds_every_key_and_its_example_is_a_spec(tmp_path):
    import re
    from pathlib import Path

    import yaml
    from pydantic import BaseModel

    from companion.sweep import SweepSpec
    from companion.sweep.spec import MavlinkSettings, OfflineSettings, RandomStarts

    text = (Path(__file__).resolve().parents[2] / "docs" / "sweeps.md").read_text()
    nested: dict[str, type[BaseModel]] = {
        "mavlink": MavlinkSettings,
        "offline": OfflineSettings,
        "starts": RandomStarts,
    }
    keys = [*SweepSpec.model_fields]
    keys += [f"{k}.{sub}" for k, model in nested.items() for sub in model.model_fields]
    missing = [k for k in keys if f"`{k}`" not in text]
    assert not missing, f"docs/sweeps.md lacks {missing}"
    example = yaml.safe_load(re.findall(r"```yaml\n(.*?)```", text, re.S)[0])
    example["missions"] = [str(MISSIONS / "paper-scene*.yaml")]
    path = tmp_path / "speeds.yaml"
    path.write_text(yaml.safe_dump(example))
    assert len(expand_tasks(load_spec(path), path)) == 90  # as its comment says
