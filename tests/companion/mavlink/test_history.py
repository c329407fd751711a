"""Where the vehicle was at a given autopilot time."""

from __future__ import annotations

import pytest

from companion.mavlink.history import History
from companion.mavlink.state import GlobalPosition, LocalPosition


def local(t_ms: int, north: float, east: float = 0.0, down: float = -10.0) -> LocalPosition:
    return LocalPosition(t_ms, north, east, down)


def test_exact_and_interpolated_positions() -> None:
    h = History[LocalPosition]()
    for t_ms, north in ((1000, 0.0), (1100, 1.0), (1200, 3.0)):
        h.add(local(t_ms, north, east=-north))
    assert h.at(1100) == local(1100, 1.0, -1.0)
    p = h.at(1150)
    assert p is not None
    assert p.time_boot_ms == 1150
    assert p.north_m == pytest.approx(2.0) and p.east_m == pytest.approx(-2.0)
    assert p.down_m == pytest.approx(-10.0)
    assert h.at(1010).north_m == pytest.approx(0.1)  # type: ignore[union-attr]
    assert h.span_ms == (1000, 1200)


def test_no_guess_outside_the_samples_or_across_a_gap() -> None:
    h = History[LocalPosition](max_gap_ms=500)
    assert h.at(0) is None
    h.add(local(1000, 0.0))
    h.add(local(1100, 1.0))
    h.add(local(3000, 2.0))  # 1.9 s gap: a dropout
    assert h.at(999) is None
    assert h.at(3001) is None
    assert h.at(2000) is None
    assert h.at(3000) == local(3000, 2.0)


def test_out_of_order_sample_goes_in_its_place_and_duplicates_replace() -> None:
    h = History[LocalPosition]()
    h.add(local(1000, 0.0))
    h.add(local(1200, 2.0))
    h.add(local(1100, 5.0))  # late UDP datagram
    assert h.at(1100) == local(1100, 5.0)
    assert h.at(1150).north_m == pytest.approx(3.5)  # type: ignore[union-attr]
    h.add(local(1200, 4.0))
    assert h.at(1200) == local(1200, 4.0)
    assert len(h) == 3


def test_reboot_starts_afresh() -> None:
    h = History[LocalPosition](reboot_ms=5000)
    h.add(local(100_000, 0.0))
    h.add(local(100_100, 1.0))
    h.add(local(50, 7.0))  # time_boot_ms restarted
    assert len(h) == 1
    assert h.at(100_050) is None
    assert h.at(50) == local(50, 7.0)


def test_bounded_length_keeps_the_newest() -> None:
    h = History[LocalPosition](maxlen=3)
    for i in range(10):
        h.add(local(i * 100, float(i)))
    assert len(h) == 3
    assert h.span_ms == (700, 900)
    h.add(local(750, 7.5))  # inserted, and the oldest goes
    assert h.span_ms == (750, 900)


def test_global_positions_interpolate_too() -> None:
    h = History[GlobalPosition]()
    h.add(GlobalPosition(0, 47.0, 8.0, 500.0, 10.0))
    h.add(GlobalPosition(200, 47.0002, 8.0004, 502.0, 12.0))
    p = h.at(50)
    assert p is not None
    assert (p.lat_deg, p.lon_deg) == (pytest.approx(47.00005), pytest.approx(8.0001))
    assert (p.alt_m, p.relative_alt_m) == (pytest.approx(500.5), pytest.approx(10.5))


def test_maxlen_must_allow_interpolation() -> None:
    with pytest.raises(ValueError, match="maxlen"):
        History[LocalPosition](maxlen=1)
