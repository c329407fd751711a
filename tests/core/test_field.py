"""The field emulator's science: expectation, noise, ground truth."""

import numpy as np
import pytest

from companion.config import FieldComponent, FieldConfig, NoiseConfig
from fakeautopilot.field import RadiationField, polygon_area

ROTATED = FieldConfig(
    particles=50000,
    components=(
        FieldComponent(weight=2.0, mean_m=(0.0, 0.0), cov_m2=((1.0, 0.6), (0.6, 0.8))),
        FieldComponent(weight=1.0, mean_m=(2.0, 1.0), cov_m2=((0.3, 0.0), (0.0, 0.3))),
    ),
    background_per_m2=50.0,
    noise=NoiseConfig(kind="poisson"),
)


def test_expected_reading_matches_monte_carlo_count_of_the_mixture():
    field = RadiationField.from_config(ROTATED)
    rng = np.random.default_rng(7)
    # Monte-Carlo: draw many mixture points and count those in the disk.
    draws = 2_000_000
    counts = rng.multinomial(draws, [c.weight for c in field.components])
    pts = np.concatenate(
        [
            rng.multivariate_normal(c.mean_m, c.cov_m2, size=n)
            for c, n in zip(field.components, counts, strict=True)
        ]
    )
    r = field.sensing_radius_m
    background = ROTATED.background_per_m2 * np.pi * r * r
    for xy in ([0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [-1.0, -0.5]):
        inside = np.count_nonzero(np.hypot(*(pts - xy).T) <= r)
        mc = ROTATED.particles * inside / draws + background
        se = ROTATED.particles * np.sqrt(inside) / draws
        assert abs(float(field.expected(xy)) - mc) < 4 * se + 1e-9


def test_poisson_readings_average_to_the_expectation():
    field = RadiationField.from_config(ROTATED)
    rng = np.random.default_rng(3)
    xy = np.array([0.5, 0.2])
    readings = np.array([field.reading(xy, rng) for _ in range(4000)])
    mean = float(field.expected(xy))
    assert abs(readings.mean() - mean) < 4 * np.sqrt(mean / len(readings))
    assert readings.var() == pytest.approx(mean, rel=0.1)  # Poisson: variance = mean


def test_particle_readings_are_counts_of_one_fixed_draw():
    field = RadiationField.from_config(FieldConfig(seed=5))
    rng = np.random.default_rng(0)
    xy = np.array([1.5, 2.0])
    first = field.reading(xy, rng)
    assert first == field.reading(xy, rng)  # same place, same particles
    assert first == float(int(first))
    assert abs(first - float(field.expected(xy))) < 5 * np.sqrt(float(field.expected(xy)))


def test_ground_truth_is_closed_and_lies_at_beta():
    field = RadiationField.from_config(FieldConfig())
    beta = 200.0
    ring = field.truth_boundary(beta)
    assert np.allclose(ring[0], ring[-1])
    assert polygon_area(ring) > 0  # counter-clockwise
    values = field.expected(ring)
    assert np.max(np.abs(values - beta)) < 0.002 * beta


def test_ground_truth_near_a_start_passes_through_it():
    field = RadiationField.from_config(FieldConfig())
    start = np.array([3.4, 2.0])
    beta = float(field.expected(start))
    ring = field.truth_boundary(beta, near_m=start)
    assert np.min(np.hypot(*(ring - start).T)) < 0.02


def test_no_closed_contour_is_a_clear_error():
    field = RadiationField.from_config(FieldConfig())
    with pytest.raises(ValueError, match="no closed contour"):
        field.truth_boundary(1e6)
