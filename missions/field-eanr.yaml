# Field scale: a real map. The European Atlas of Natural Radiation's terrestrial
# gamma dose rate over the Bohemian Massif, its 10 km cells flown at 1:100 (100 m),
# and its closed 110 nSv/h region, about 370 m x 310 m here, mapped at 30 m above
# ground, 5 m/s, one reading a second, with the GNSS a survey drone has.
# Map: Tollefsen T., De Cort M., Cinelli G., Gruber V., Bossew P. (2016), European
# Commission, Joint Research Centre, PID http://data.europa.eu/89h/jrc-eanr-07_terrestrial-gamma-dose,
# CC BY 4.0, (c) European Union 1995-2024; a 50 x 50-cell window, coordinates shifted
# (missions/maps/eanr_tgdr_bohemia_10km.csv says how). The 1:100 scale is a modelling
# choice: the real field is 100 times larger and smoother than a low-altitude map.
# Today the contour follower does not map it: the region is a plateau barely over
# its threshold (peak 121 nSv/h, background 100 around it), and from 30 m the
# readings change by a few per cent across it; the flight ends `suspect` after
# its budget of closures, never `done` (docs/results/field_scale.md).
name: field-eanr
origin: {lat_deg: 49.30, lon_deg: 15.10, alt_m: 450.0}
sensor:
  rate_hz: 1.0                    # a dose-rate probe read once a second
  units: cps
  calibration: {}                 # a 2x2-inch NaI(Tl) for Cs-137 (docs/fields.md)
mission:
  start_m: [352.6, 200.0]         # on the 110 nSv/h boundary, its east side
  threshold: {value: 110, units: nSv/h}
  scale_m: 120                    # about a third of the region's width
  altitude_m: 30.0
  cruise_speed_m_s: 5.0
  geofence: {kind: circle, center_m: [170, 160], radius_m: 450}
  # no look just to check a loop that passes its checks (second_look_check_count is
  # 1 at the paper's scale): measured there only; here it costs 0.9x the boundary
  # (the hotspot: 1,723 m of path for 903 m) and this region has no bay to cut
  tracker: {method: contour, contour: {second_look_check_count: 0}}
sim:
  detector: {model: aerial}
  field:
    raster: {path: maps/eanr_tgdr_bohemia_10km.csv, units: nSv/h, scale: 0.01, offset_m: [-2700, -2400]}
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
