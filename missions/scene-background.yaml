# The paper's scene 2 over a uniform background, read with fresh Poisson noise.
# Background 200 per m^2 adds ~39 counts per reading; each reading is a new Poisson draw.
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
      - {weight: 1.0, mean_m: [1.000, 2.000], cov_m2: [[2.0000, 0.0000], [0.0000, 0.5000]]}
      - {weight: 1.0, mean_m: [2.000, 2.000], cov_m2: [[1.0000, 0.0000], [0.0000, 1.0000]]}
    background_per_m2: 200.0
    noise: {kind: poisson}
    seed: 1
