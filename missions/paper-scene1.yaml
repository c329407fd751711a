# The paper's Fig. 2(a): scene 1, a two-component Gaussian mixture.
# mu1 = [1, 2], mu2 = [2.0, 5.0], pi1 = pi2 = 1, Sigma1 = [2, 0; 0, .5], Sigma2 = I.
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}  # local frame: x east, y north [m]
mission:
  start_m: [3.2, 2.0]            # x0, on the boundary: beta = z(x0)
  threshold: start
  tracker: {method: adaptive_ekf}
sim:
  field:
    particles: 20000
    sensing_radius_m: 0.25
    components:
      - {weight: 1.0, mean_m: [1.0, 2.0], cov_m2: [[2.0, 0.0], [0.0, 0.5]]}
      - {weight: 1.0, mean_m: [2.0, 5.0], cov_m2: [[1.0, 0.0], [0.0, 1.0]]}
    background_per_m2: 0.0
    noise: {kind: particles}
    seed: 1
