# Field scale from a crew's own GeoTIFF (issue 33's trial, rebuilt): an irregular Cs-137
# patch, three overlapping deposits on a natural background, on 5 m cells in UTM zone 54N
# (EPSG:32654; missions/maps/make_patch_utm54n.py writes it). Outlined at 0.23 uSv/h
# 1 m above ground, flown at 30 m, 5 m/s, one reading a second, a plain GNSS.
name: field-patch
origin: {lat_deg: 37.52, lon_deg: 140.92, alt_m: 200.0}
sensor:
  rate_hz: 1.0
  units: cps
  calibration: {}                 # a 2x2-inch NaI(Tl) for Cs-137 (docs/fields.md)
mission:
  start_m: [780.0, 377.4]         # on the 0.23 uSv/h line on the ground, its east side
  threshold: {value: 0.23, units: uSv/h}
  scale_m: 140                    # about a third of the region's width
  altitude_m: 30.0
  cruise_speed_m_s: 5.0
  geofence: {kind: circle, center_m: [450, 450], radius_m: 700}
  tracker: {method: contour, contour: {second_look_check_count: 0}}
sim:
  detector: {model: aerial}
  field:
    raster: {path: maps/patch_utm54n_5m.tif, units: uSv/h}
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
    gps_accuracy_m: 1.0
    gps_error_correlation_s: 120.0
