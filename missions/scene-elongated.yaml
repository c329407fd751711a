# An elongated region rotated by 30 deg: one Gaussian, sigma 1.6 m by 0.6 m.
# Its ends are tight bends the follower must turn round.
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}  # local frame: x east, y north [m]
mission:
  start_m: [0.4, -0.7]            # x0, on the boundary: beta = z(x0)
  threshold: start
  tracker: {method: contour}
sim:
  field:
    particles: 20000
    sensing_radius_m: 0.25
    components:
      - {weight: 1.0, mean_m: [0.000, 0.000], cov_m2: [[2.0100, 0.9526], [0.9526, 0.9100]]}
    background_per_m2: 0.0
    noise: {kind: particles}
    seed: 1
