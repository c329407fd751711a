"""Fuzz the mission loader, the MAVLink intake and the replay, 10,000 cases each, and count.

The targets are the test suite's (``tests/fuzz/*_cases.py``): the same
generators and the same judgement of each case, run here far longer than
the suite's seeded share. Per target it prints the cases run, the crashes
(any exception the target does not allow: a traceback a user would see, or
an insane result), the hangs (a case over ``--hang-s`` of wall time) and the
time, and writes every crashing input to ``--out`` to be replayed.

Warnings are errors, as in the suite.

    python benchmarks/fuzz.py                                # 10,000 cases per target, seed 0
    python benchmarks/fuzz.py --cases 2000 --targets frames --seed 7
    python benchmarks/fuzz.py --atheris frames --cases 100000   # coverage-guided, if installed

With ``--atheris TARGET``, the frames or missions target is driven by
atheris (libFuzzer, coverage-guided) instead of hypothesis, where atheris
installs (``pip install atheris``; Linux and macOS wheels).
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "fuzz"))


class Hang(Exception):
    """A case ran over its wall-time limit."""


@dataclass
class Tally:
    """What one target's run found."""

    cases: int = 0
    crashes: int = 0
    hangs: int = 0
    seconds: float = 0.0
    kinds: Counter[str] = field(default_factory=Counter)
    slowest_s: float = 0.0


@contextlib.contextmanager
def _limit(seconds: float) -> Iterator[None]:
    def expired(signum: int, frame: Any) -> None:
        raise Hang(f"over {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _targets(work: Path) -> dict[str, tuple[st.SearchStrategy[Any], Callable[[Any], Any]]]:
    import flight_cases
    import frame_cases
    import mission_cases

    return {
        "missions": (
            mission_cases.mission_cases(),
            lambda c: mission_cases.run(c, work / "m.yaml"),
        ),
        "frames": (frame_cases.frame_cases(), frame_cases.run),
        "flights": (
            flight_cases.flight_cases(),
            lambda c: flight_cases.run(c, work / "flight.jsonl"),
        ),
    }


def _save(out: Path, name: str, k: int, case: Any, error: BaseException) -> None:
    out.mkdir(parents=True, exist_ok=True)
    data = b"".join(case.chunks) if hasattr(case, "chunks") else case
    (out / f"{name}-{k}.bin").write_bytes(data)
    (out / f"{name}-{k}.txt").write_text("".join(traceback.format_exception(error)))


def run_hypothesis(name: str, cases: int, seed_: int, hang_s: float, out: Path) -> Tally:
    """Run `cases` hypothesis cases of target `name`; every case is judged, none stops the run."""
    tally = Tally()
    with tempfile.TemporaryDirectory(prefix=f"isoline-fuzz-{name}-") as work:
        strategy, target = _targets(Path(work))[name]

        @seed(seed_)
        @settings(
            max_examples=cases,
            deadline=None,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
        @given(strategy)
        def one(case: Any) -> None:
            tally.cases += 1
            started = time.perf_counter()
            try:
                with _limit(hang_s), warnings.catch_warnings():
                    warnings.simplefilter("error")
                    target(case)
            except Hang as exc:
                tally.hangs += 1
                _save(out, f"{name}-hang", tally.cases, case, exc)
            except Exception as exc:  # the target allows none: each is a crash
                tally.crashes += 1
                tally.kinds[f"{type(exc).__name__}: {str(exc)[:70]}"] += 1
                _save(out, name, tally.cases, case, exc)
            tally.slowest_s = max(tally.slowest_s, time.perf_counter() - started)

        started = time.perf_counter()
        one()
        tally.seconds = time.perf_counter() - started
    return tally


def run_atheris(name: str, cases: int, seed_: int) -> int:
    """Drive target `name` (frames or missions) with atheris for `cases` runs; libFuzzer reports.

    The corpus starts from real inputs, so libFuzzer mutates from there: the
    mission files of ``missions/``, or frames the companion reads, signed
    and not. A frames input's first byte picks the signing (off, required,
    optional), the rest is the stream, delivered in three chunks.
    """
    import atheris  # optional: only where it installs

    # coverage of our own code and the YAML parser: what the targets are for
    with atheris.instrument_imports(include=["companion", "yaml"]):
        import frame_cases
        import mission_cases

    work = Path(tempfile.mkdtemp(prefix=f"isoline-atheris-{name}-"))
    corpus = work / "corpus"
    corpus.mkdir()
    if name == "missions":
        for path in mission_cases.MISSIONS.glob("*.yaml"):
            (corpus / path.name).write_bytes(path.read_bytes())
    else:
        for k, data in enumerate(frame_cases.seed_streams()):
            (corpus / f"stream-{k}").write_bytes(bytes([k % 3]) + data)

    def frames(data: bytes) -> None:
        if not data:
            return
        stream, third = data[1:], max(1, (len(data) - 1) // 3)
        pieces = (stream[:third], stream[third : 2 * third], stream[2 * third :])
        signing = ("off", "required", "optional")[data[0] % 3]
        frame_cases.run(frame_cases.FrameCase(pieces, signing, frame_cases.Autopilot.PX4))

    def missions(data: bytes) -> None:
        mission_cases.run(data, work / "m.yaml")

    one = {"frames": frames, "missions": missions}[name]
    flags = [f"-runs={cases}", "-max_len=8192", "-len_control=0", f"-seed={seed_ + 1}"]
    atheris.Setup([sys.argv[0], *flags, str(corpus)], one)
    atheris.Fuzz()
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--cases", type=int, default=10_000, help="cases per target (10000)")
    p.add_argument("--targets", default="missions,frames,flights")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hang-s", type=float, default=10.0, help="a case over this is a hang [s]")
    p.add_argument("--out", type=Path, default=Path("out/fuzz"), help="crashing inputs go here")
    p.add_argument("--atheris", choices=("frames", "missions"), help="drive one with atheris")
    args = p.parse_args()
    if args.atheris:
        return run_atheris(args.atheris, args.cases, args.seed)
    print(f"fuzz: {args.cases} cases per target, seed {args.seed}, hang over {args.hang_s:g} s")
    columns = ("cases", "crashes", "hangs", "time_s", "slowest_s")
    print(f"{'target':<10} " + " ".join(f"{c:>9}" for c in columns))
    failed = 0
    for name in args.targets.split(","):
        t = run_hypothesis(name, args.cases, args.seed, args.hang_s, args.out)
        failed += t.crashes + t.hangs
        print(
            f"{name:<10} {t.cases:>9} {t.crashes:>9} {t.hangs:>9} {t.seconds:>9.1f} "
            f"{t.slowest_s:>9.2f}",
            flush=True,
        )
        for kind, n in t.kinds.most_common():
            print(f"           {n} x {kind}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
