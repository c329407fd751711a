# Field scale: an elongated plume about 1.5 km long, as a release carried by a
# steady wind lays it down (three Gaussians along 30 degrees north of east,
# falling off downwind; invented, plausible), on a uniform natural background of
# 60 nSv/h. Outlined at 0.23 uSv/h 1 m above ground from 40 m, at 8 m/s, one
# reading a second.
name: field-plume
origin: {lat_deg: 51.39, lon_deg: 30.10, alt_m: 110.0}
sensor:
  rate_hz: 1.0
  units: cps
  calibration: {}                 # a 2x2-inch NaI(Tl) for Cs-137 (docs/fields.md)
mission:
  start_m: [665.0, 197.0]         # on the 0.23 uSv/h line on the ground, its south side
  threshold: {value: 0.23, units: uSv/h}
  scale_m: 120                    # the plume is about 360 m wide: lengths follow its width
  altitude_m: 40.0
  cruise_speed_m_s: 8.0
  geofence: {kind: circle, center_m: [420, 240], radius_m: 900}
  # no look just to check a loop that passes its checks (second_look_check_count is
  # 1 at the paper's scale): measured there only; here it costs 0.9x the boundary
  # (the hotspot: 1,723 m of path for 903 m) and this region has no bay to cut
  tracker: {method: contour, contour: {second_look_check_count: 0}}
sim:
  detector: {model: aerial}
  field:
    units: uSv/h
    uniform_level: 0.06
    components:                   # peaks in uSv/h at 1 m
      - {peak: 2.0, mean_m: [174, 100], cov_m2: [[43776, 23944], [23944, 16128]]}
      - {peak: 1.2, mean_m: [416, 240], cov_m2: [[50448, 26133], [26133, 20272]]}
      - {peak: 0.6, mean_m: [693, 400], cov_m2: [[45136, 21588], [21588, 20208]]}
    noise: {kind: poisson}
    seed: 1
  vehicle:
    max_speed_horizontal_m_s: 12.0
    max_accel_horizontal_m_s2: 3.0
    max_speed_up_m_s: 3.0
    max_speed_down_m_s: 2.0
    takeoff_alt_m: 40.0
    return_alt_m: 50.0
    land_speed_m_s: 1.0
    battery_capacity_mah: 22000
    current_flying_a: 30.0
    gps_accuracy_m: 1.0           # plain GNSS: about 1 m, an error drifting over minutes
    gps_error_correlation_s: 120.0
