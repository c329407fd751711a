# A horseshoe: seven Gaussians on an arc of radius 2 m, open to the east.
# The notch (the hole, reached through the opening) is seen whole from no interior point:
# the paper's polar tracker cannot represent this boundary.
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}  # local frame: x east, y north [m]
mission:
  start_m: [0.0, 2.8]            # x0, on the boundary: beta = z(x0)
  threshold: start
  tracker: {method: contour}
sim:
  field:
    particles: 20000
    sensing_radius_m: 0.25
    components:
      - {weight: 1.0, mean_m: [1.414, 1.414], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 1.0, mean_m: [0.000, 2.000], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 1.0, mean_m: [-1.414, 1.414], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 1.0, mean_m: [-2.000, 0.000], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 1.0, mean_m: [-1.414, -1.414], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 1.0, mean_m: [-0.000, -2.000], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 1.0, mean_m: [1.414, -1.414], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
    background_per_m2: 0.0
    noise: {kind: particles}
    seed: 1
