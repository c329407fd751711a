# A small region: one narrow Gaussian (sigma 0.3 m), its boundary about 2 sensing radii across.
# Flown slower: a tight boundary needs a tight turn (radius = speed / turn rate).
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}  # local frame: x east, y north [m]
mission:
  start_m: [0.45, 0.0]            # x0, on the boundary: beta = z(x0)
  threshold: start
  tracker: {method: contour}
  cruise_speed_m_s: 0.5
sim:
  field:
    particles: 20000
    sensing_radius_m: 0.25
    components:
      - {weight: 1.0, mean_m: [0.000, 0.000], cov_m2: [[0.0900, 0.0000], [0.0000, 0.0900]]}
    background_per_m2: 0.0
    noise: {kind: particles}
    seed: 1
