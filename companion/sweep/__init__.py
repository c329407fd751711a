"""Sweeps: many flights of many missions on ``dask.distributed``, one row each.

- ``spec``: the spec file's schema (missions, methods, seeds, starts, overrides, mode);
- ``tasks``: a spec's tasks, each a pure function of its inputs, named by their hash;
- ``flights``: one task flown, offline or through MAVLink with its own fake autopilot;
- ``deadline``: the wall-time limit of an offline flight;
- ``runner``: the tasks on a Dask cluster, retried once, resumed, a killed worker's rerun;
- ``store``: ``results.jsonl`` as the results arrive, and the parquet and CSV tables;
- ``report``: the summary (mean, std, 95 % CI per cell) and the box plots;
- ``progress``: the progress bar's line;
- ``command``: ``companion sweep``.
"""

from companion.sweep.flights import FlightRun
from companion.sweep.runner import (
    ClusterSpec,
    SchedulerUnreachable,
    SweepFailed,
    open_client,
    run_sweep,
    sweep_rows,
)
from companion.sweep.spec import SweepSpec, load_spec
from companion.sweep.store import ResultStore
from companion.sweep.tasks import Task, build_mission, expand_tasks

__all__ = [
    "ClusterSpec",
    "FlightRun",
    "ResultStore",
    "SchedulerUnreachable",
    "SweepFailed",
    "SweepSpec",
    "Task",
    "build_mission",
    "expand_tasks",
    "load_spec",
    "open_client",
    "run_sweep",
    "sweep_rows",
]
