# Three lobes around a centre: a clover with three concave bays.
# Each bay between two lobes is a concave stretch of boundary.
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}  # local frame: x east, y north [m]
mission:
  start_m: [0.0, 2.3]            # x0, on the boundary: beta = z(x0)
  threshold: start
  tracker: {method: contour}
sim:
  field:
    particles: 20000
    sensing_radius_m: 0.25
    components:
      - {weight: 1.0, mean_m: [0.000, 1.600], cov_m2: [[0.2500, 0.0000], [0.0000, 0.2500]]}
      - {weight: 1.0, mean_m: [-1.386, -0.800], cov_m2: [[0.2500, 0.0000], [0.0000, 0.2500]]}
      - {weight: 1.0, mean_m: [1.386, -0.800], cov_m2: [[0.2500, 0.0000], [0.0000, 0.2500]]}
      - {weight: 0.8, mean_m: [0.000, 0.000], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
    background_per_m2: 0.0
    noise: {kind: particles}
    seed: 1
