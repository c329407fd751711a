"""The whole suite's settings: one thread a matrix, and how ``make test`` shares the work.

OpenBLAS starts a thread a core for every matrix, and its threads spin while
they wait: with the suite on two workers (``make test``: pytest-xdist), a
second copy of it beside, or any other load, a kriged map's solves ran 5-8
times slower on two threads than on one (a lawnmower survey's map: 2.2 s on
two, 0.25 s on one). Each worker, and every fake autopilot and Dask worker it
starts (they inherit the environment), computes on one thread; the product
itself is left as it was. A value already set in the environment wins.
"""

import os

import pytest

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")


# What ``make test`` runs first on its workers: the files that take longest (measured
# with ``pytest --durations=50``; a whole flight over UDP, a sweep's cluster, a killed
# and resumed demo), so that none of them starts last and leaves the others idle. Every
# other file follows in its own order; one missing here only runs later.
LONGEST_FIRST = (
    "tests/integration/test_link_hijack.py",  # four demo flights over UDP, one attacked each way
    "tests/integration/test_resume.py",
    "tests/integration/test_signing_udp.py",
    "tests/sweep/test_sweep_cli.py",
    "tests/integration/test_udp.py",
    "tests/integration/test_sensor_sources.py",  # seven demo flights, four on their own
    "tests/integration/test_lockstep.py",  # with test_readme_demo.py: make demo's flight
    "tests/integration/test_readme_demo.py",
    "tests/sweep/test_runner.py",
    "tests/integration/test_check.py",
    "tests/integration/test_failsafes.py",
    "tests/integration/test_field_missions.py",
    "tests/integration/test_memory_flight.py",
    "tests/integration/test_signing_flight.py",
    "tests/integration/test_cli.py",
    "tests/integration/test_scale.py",
    "tests/integration/",
    "tests/sweep/",
)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under ``--dist loadgroup``, a file is one worker's (its module fixtures, a flight
    each, are made once), unless its tests name a group of their own (``xdist_group``:
    a session fixture shared across files); and the longest files go first."""
    root = config.rootpath

    def path_of(item: pytest.Item) -> str:
        return item.path.relative_to(root).as_posix()

    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(path_of(item)))

    def rank(item: pytest.Item) -> int:
        path = path_of(item)
        return next((i for i, p in enumerate(LONGEST_FIRST) if path.startswith(p)), 99)

    items.sort(key=rank)  # stable: each file's tests keep their order
