# The demo: the paper's scene 2 (Fig. 2(b)) flown with our contour follower.
# mu1 = [1, 2], mu2 = [2.0, 2.0], pi1 = pi2 = 1, Sigma1 = [2, 0; 0, .5], Sigma2 = I.
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}  # local frame: x east, y north [m]
mission:
  start_m: [3.4, 2.0]            # x0, on the boundary: beta = z(x0)
  threshold: start
  tracker: {method: contour}
sim:
  field:
    particles: 20000
    sensing_radius_m: 0.25
    components:
      - {weight: 1.0, mean_m: [1.0, 2.0], cov_m2: [[2.0, 0.0], [0.0, 0.5]]}
      - {weight: 1.0, mean_m: [2.0, 2.0], cov_m2: [[1.0, 0.0], [0.0, 1.0]]}
    background_per_m2: 0.0
    noise: {kind: particles}
    seed: 1
