"""The reading filter of the ``adaptive_ekf`` tracker: eq. (9)'s z(x_t), denoised.

The paper observes ``h(x_t) = [rho_t, theta_t, z(x_t)] + [0, 0, w_t]``
(eq. (9)) and says an EKF "makes a better prediction", without giving its
state or noise. The position part of eq. (9) is noise-free, so filtering it
changes nothing; what needs denoising is the reading. Our filter therefore
tracks the field along the vehicle's path:

==========  =============================================  ==========
symbol      meaning                                        unit
==========  =============================================  ==========
x = [z, g]  field value at the vehicle, radial derivative  counts, counts/m
F           [[1, d_rho], [0, 1]]: z moves by g * d_rho     -
Q           diag((q_z beta d)^2, (q_g beta d)^2)           d = metres flown
H           [1, 0]: the sensor reads z                     -
R           r * max(z_meas, 1): counting noise is Poisson  counts^2
==========  =============================================  ==========

The prediction ``z+ = z + g * d_rho`` is the first-order expansion of the
unknown field ``z(x)`` around the current point, which is what makes it an
*extended* filter: the Jacobian of the field is estimated with the state.

>>> f = ReadingFilter(beta=100.0, first_reading=100.0, initial_gradient_per_m=-1.0,
...                   reading_var_per_count=1.0, process_std_per_m=0.1, gradient_std_per_m=0.05)
>>> round(f.step(d_rho_m=0.0, distance_m=0.1, reading=100.0), 3)
100.0
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

__all__ = ["ReadingFilter"]

_H = np.array([[1.0, 0.0]])


def _h_jacobian(x: np.ndarray) -> np.ndarray:
    return _H


def _hx(x: np.ndarray) -> np.ndarray:
    return _H @ x


class ReadingFilter:
    """A two-state EKF on the reading along the path (see the module docstring).

    Parameters
    ----------
    beta
        The threshold [counts]; scales the process noise.
    first_reading
        The first reading [counts], the prior mean of z.
    initial_gradient_per_m
        Prior mean of dz/drho as a fraction of beta per metre.
    reading_var_per_count
        r in R = r * max(z, 1).
    process_std_per_m, gradient_std_per_m
        q_z and q_g of Q, as fractions of beta per metre flown.
    """

    def __init__(
        self,
        *,
        beta: float,
        first_reading: float,
        initial_gradient_per_m: float,
        reading_var_per_count: float,
        process_std_per_m: float,
        gradient_std_per_m: float,
    ) -> None:
        self.beta = beta
        self.r = reading_var_per_count
        self.q_z = process_std_per_m
        self.q_g = gradient_std_per_m
        self.kf = ExtendedKalmanFilter(dim_x=2, dim_z=1)
        self.kf.x = np.array([[first_reading], [initial_gradient_per_m * beta]])
        self.kf.P = np.diag([self.r * max(first_reading, 1.0), beta**2])

    @property
    def value(self) -> float:
        """The filtered reading z [counts]."""
        return float(self.kf.x[0, 0])

    @property
    def gradient_per_m(self) -> float:
        """The estimated dz/drho [counts/m]."""
        return float(self.kf.x[1, 0])

    def step(self, *, d_rho_m: float, distance_m: float, reading: float) -> float:
        """Predict over one move, update with its reading, return the filtered z."""
        # x- = F x: the field changes by its radial derivative times the radial move
        self.kf.F = np.array([[1.0, d_rho_m], [0.0, 1.0]])
        # Q grows with the distance flown: the further, the less we know
        self.kf.Q = np.diag(
            [(self.q_z * self.beta * distance_m) ** 2, (self.q_g * self.beta * distance_m) ** 2]
        )
        self.kf.predict()
        # y = z - H x-; K = P- H^T (H P- H^T + R)^-1; x+ = x- + K y
        self.kf.update(
            np.array([[reading]]), _h_jacobian, _hx, R=np.array([[self.r * max(reading, 1.0)]])
        )
        return self.value
