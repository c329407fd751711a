"""Hausdorff and the boundary fits on shapes with known answers."""

import numpy as np
import pytest

from companion.estimation import fit_periodic, fit_periodic_model, fit_polynomial
from companion.evaluation import hausdorff_m, mean_distance_m, path_length_m


def circle(radius, n=400, centre=(0.0, 0.0)):
    t = np.linspace(0, 2 * np.pi, n)
    return np.c_[centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)]


@pytest.mark.parametrize(("r1", "r2"), [(1.0, 1.5), (2.0, 2.1), (0.5, 3.0)])
def test_hausdorff_of_concentric_circles_is_the_difference_of_radii(r1, r2):
    assert hausdorff_m(circle(r1), circle(r2)) == pytest.approx(r2 - r1, abs=2e-3)
    assert mean_distance_m(circle(r1), circle(r2)) == pytest.approx(r2 - r1, abs=2e-3)


def test_hausdorff_sees_a_missing_lobe_that_mean_distance_hides():
    base = circle(1.0)
    with_spike = base.copy()
    with_spike[100] = [0.0, 3.0]  # one vertex far out
    worst = hausdorff_m(with_spike, base)
    assert worst > 1.9
    assert mean_distance_m(with_spike, base) < 0.1 * worst


def test_path_length_of_a_circle_is_its_perimeter():
    assert path_length_m(circle(2.0, n=2000)) == pytest.approx(4 * np.pi, rel=1e-4)


def test_periodic_fit_recovers_a_known_ellipse_from_noisy_samples():
    rng = np.random.default_rng(11)
    t = np.sort(rng.uniform(0, 2 * np.pi, 150))
    truth = np.c_[1.0 + 2.5 * np.cos(t), -0.5 + 1.2 * np.sin(t)]
    noisy = truth + rng.normal(0, 0.05, truth.shape)
    ring = fit_periodic(noisy)
    tt = np.linspace(0, 2 * np.pi, 1000)
    ellipse = np.c_[1.0 + 2.5 * np.cos(tt), -0.5 + 1.2 * np.sin(tt)]
    assert np.allclose(ring[0], ring[-1])
    # well inside the noise: the fit averages it out
    assert hausdorff_m(ring, ellipse) < 0.06
    assert mean_distance_m(ring, ellipse) < 0.02
    model = fit_periodic_model(noisy)
    assert model.residual_std_m == pytest.approx(0.05 * np.sqrt(2), rel=0.25)


def test_periodic_fit_follows_a_non_star_shaped_curve():
    # a kidney: no interior point sees it whole, so rho(theta) cannot describe it
    t = np.linspace(0, 2 * np.pi, 240, endpoint=False)
    r = 1.0 + 0.6 * np.cos(2 * t) ** 2
    kidney = np.c_[r * np.cos(t), 0.4 * r * np.sin(t) + 0.8 * np.cos(t) ** 2]
    ring = fit_periodic(kidney)
    assert hausdorff_m(ring, np.vstack([kidney, kidney[:1]])) < 0.03


def test_polynomial_fit_of_a_circle_about_its_centre_is_the_circle():
    pts = circle(1.7, n=80)[:-1]
    ring = fit_polynomial(pts, (0.0, 0.0), degree=4)
    assert hausdorff_m(ring, circle(1.7)) < 1e-3


def test_fits_refuse_too_few_points():
    with pytest.raises(ValueError, match="at least 5 points"):
        fit_periodic(circle(1.0, n=4))
