"""The README's example of ``make demo`` is what ``make demo`` prints (issue 35, item 4).

The README's example after "`make demo` runs" is compared, line by line,
with the end of what the demo printed (``made_demo``: the same command, flown
once for the tests that need it), the progress lines left out as the README
says: the words exactly, each figure within :data:`REL` of it plus a few
units of its last printed digit. The lockstep demo is one flight wherever it
runs, but not to the last reading: whether the reading that comes in as the
acquire phase begins is its first is a matter of the host's timing (the
Hausdorff distance was 0.058 and 0.068 m over runs). The wall time the README
gives is checked against the sim's: at 5x, the flight alone takes a fifth of it.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
REL = 0.1  # a figure may differ from the README's by 10 % of it ...
LAST_DIGITS = 5  # ... and five units of its last printed digit
NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
# what the README leaves out, as it says: the progress lines (every 2 s of wall time, so as
# many as the host takes), and the pace, printed only on a host too slow for 5x
LEFT_OUT = ("[", "  the simulator ran at ")

pytestmark = pytest.mark.xdist_group("made_demo")


def _readme() -> str:
    return (ROOT / "README.md").read_text(encoding="utf-8")


def readme_demo_lines() -> list[str]:
    """The README's example of what ``make demo`` ends with."""
    text = _readme()
    found = re.search(r"```text\n(.*?)```", text[text.index("`make demo` runs") :], re.S)
    assert found is not None, "README.md: no ```text block after '`make demo` runs'"
    return found.group(1).splitlines()


def figures_agree(said: str, printed: str) -> bool:
    """Whether two lines say the same words, their figures within the tolerance.

    >>> figures_agree("132 samples, Hausdorff 0.058 m", "130 samples, Hausdorff 0.068 m")
    True
    >>> figures_agree("132 samples", "81 samples"), figures_agree("path 25.9 m", "area 25.9 m")
    (False, False)
    """
    if NUMBER.split(said) != NUMBER.split(printed):
        return False
    for a, b in zip(NUMBER.findall(said), NUMBER.findall(printed), strict=True):
        digit = 10.0 ** -len(a.partition(".")[2])
        if abs(float(a) - float(b)) > REL * abs(float(a)) + LAST_DIGITS * digit:
            return False
    return True


def test_make_demo_is_the_command_the_readme_and_the_fixture_run(made_demo) -> None:
    recipe = re.search(
        r"^demo: .*\n\t\$\(BIN\)/companion (.*)$", (ROOT / "Makefile").read_text(), re.M
    )
    assert recipe is not None and recipe.group(1).split() == made_demo.argv
    assert f"`make demo` runs `companion {' '.join(made_demo.argv)}`" in _readme()


def test_the_readmes_demo_output_is_what_make_demo_prints(made_demo) -> None:
    said = readme_demo_lines()
    printed = [line for line in made_demo.printed.splitlines() if not line.startswith(LEFT_OUT)]
    tail = printed[len(printed) - len(said) :]
    assert said[0] == "tracker closed" and tail[0] == said[0], "\n".join(printed)
    wrong = [(s, p) for s, p in zip(said, tail, strict=True) if not figures_agree(s, p)]
    assert wrong == [], "README.md says / make demo printed:\n" + "\n".join(
        f"  {s}\n  {p}\n" for s, p in wrong
    )


def test_the_readmes_demo_figures_are_the_flights(made_demo) -> None:
    """The sentence before the example: the sim seconds, and the wall seconds they take at 5x."""
    summary = made_demo.summary
    found = re.search(r"its (\d+) s of flight in about (\d+) s of wall\s+time", _readme())
    assert found is not None
    flight_s, wall_s = (int(v) for v in found.groups())
    assert figures_agree(str(flight_s), f"{summary['flight_time_s']:.0f}")
    assert wall_s == round(flight_s / float(made_demo.argv[-1]))
