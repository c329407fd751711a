# Two blobs joined by a thin bridge (a narrow neck about 0.6 m wide).
# Both sides of the neck pass within a metre of each other, running opposite ways.
origin: {lat_deg: 36.4440, lon_deg: 136.5930, alt_m: 0.0}  # local frame: x east, y north [m]
mission:
  start_m: [-2.0, 0.9]            # x0, on the boundary: beta = z(x0)
  threshold: start
  tracker: {method: contour}
sim:
  field:
    particles: 20000
    sensing_radius_m: 0.25
    components:
      - {weight: 1.0, mean_m: [-2.000, 0.000], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 1.0, mean_m: [2.000, 0.000], cov_m2: [[0.3600, 0.0000], [0.0000, 0.3600]]}
      - {weight: 0.6, mean_m: [0.000, 0.000], cov_m2: [[1.5000, 0.0000], [0.0000, 0.0900]]}
    background_per_m2: 0.0
    noise: {kind: particles}
    seed: 1
