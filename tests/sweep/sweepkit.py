"""What the sweep tests share: spec files, a failing flight, the fakes left running."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import yaml

from companion.sweep import Task, expand_tasks, load_spec

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def write_spec(directory: Path, **keys: Any) -> Path:
    """A spec file in ``directory``: paper scene 2, summaries only, with ``keys``."""
    spec = {"missions": [str(MISSIONS / "paper-scene2.yaml")], "outputs": "summary", **keys}
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def tasks_of(directory: Path, **keys: Any) -> list[Task]:
    """The tasks of :func:`write_spec`'s spec."""
    path = write_spec(directory, **keys)
    return expand_tasks(load_spec(path), path)


def jsonl(out: Path) -> list[dict[str, Any]]:
    """Every record of a sweep's ``results.jsonl``, in order."""
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]


class FailingFlight:
    """A flight that raises on its first ``failures[seed]`` attempts at a task of that seed,
    and returns the seed as its figure otherwise (the attempts are counted in files under
    ``marks``: they run in the workers' processes)."""

    def __init__(self, marks: Path, failures: dict[int, int]) -> None:
        self.marks, self.failures = marks, failures

    def __call__(self, task: Task, timeout_s: float) -> dict[str, Any]:
        mark = self.marks / task.task_id
        with mark.open("a") as fh:
            fh.write("x")
        tries = len(mark.read_text())
        if tries <= self.failures.get(task.seed or 0, 0):
            raise RuntimeError(f"seed {task.seed} attempt {tries} broke")
        return {"figure": float(task.seed or 0)}


def fakes_running(marker: str) -> list[int]:
    """The pids of fake autopilots whose command line holds ``marker`` (a test's tmp_path)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if "fakeautopilot.cli" in cmd and marker in cmd:
            found.append(int(entry.name))
    return [pid for pid in found if pid != os.getpid()]
