# Field scale with a hidden lobe (issue 33): the field hotspot's Cs-137 deposition, its
# second Gaussian replaced by a narrow one (sigma 12 m, 2 uSv/h at its peak) on the
# region's south-east edge. On the ground the 0.23 uSv/h line runs out round it, a bulb
# on a neck; from 30 m the detector's footprint (half its weight within 53 m) smooths
# the bulb and its neck away, and the line it sees runs round both, 36 m off the
# ground's at worst. The ground model's line, after the ground survey, is to bring the
# lobe back, or at least its band to hold it (docs/results/ground_model.md).
# Background and map as missions/field-hotspot.yaml: the European Atlas of Natural
# Radiation's terrestrial gamma dose rate, Tollefsen T., De Cort M., Cinelli G., Gruber
# V., Bossew P. (2016), European Commission, JRC, PID
# http://data.europa.eu/89h/jrc-eanr-07_terrestrial-gamma-dose, CC BY 4.0, (c) European
# Union 1995-2024; a window cut out, coordinates shifted.
name: field-lobe
origin: {lat_deg: 37.52, lon_deg: 140.92, alt_m: 200.0}
sensor:
  rate_hz: 1.0
  units: cps
  calibration: {}                 # a 2x2-inch NaI(Tl) for Cs-137 (docs/fields.md)
mission:
  start_m: [397.0, 295.0]         # on the 0.23 uSv/h line on the ground, its east side
  threshold: {value: 0.23, units: uSv/h}
  scale_m: 100                    # about a third of the region's width
  altitude_m: 30.0
  cruise_speed_m_s: 5.0
  geofence: {kind: circle, center_m: [250, 250], radius_m: 500}
  # no look just to check a loop that passes its checks (second_look_check_count is
  # 1 at the paper's scale): measured there only; here it costs 0.9x the boundary
  # (the hotspot: 1,723 m of path for 903 m) and this region has no bay to cut
  tracker: {method: contour, contour: {second_look_check_count: 0}}
sim:
  detector: {model: aerial}
  field:
    raster: {path: maps/eanr_tgdr_bohemia_10km.csv, units: nSv/h, scale: 0.01, offset_m: [-4000, -3700]}
    components:                   # peaks in the map's units, nSv/h at 1 m
      - {peak: 1200, mean_m: [250, 250], cov_m2: [[5600, 1800], [1800, 3200]]}
      - {peak: 2000, mean_m: [380, 200], cov_m2: [[144, 0], [0, 144]]}   # the lobe
    noise: {kind: poisson}
    seed: 1
  vehicle:
    max_speed_horizontal_m_s: 12.0
    max_accel_horizontal_m_s2: 3.0
    max_speed_up_m_s: 3.0
    max_speed_down_m_s: 2.0
    takeoff_alt_m: 30.0
    return_alt_m: 40.0
    land_speed_m_s: 1.0
    battery_capacity_mah: 16000
    current_flying_a: 30.0
    gps_accuracy_m: 1.0           # plain GNSS: about 1 m, an error drifting over minutes
    gps_error_correlation_s: 120.0
