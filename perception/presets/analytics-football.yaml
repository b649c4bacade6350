# Football (soccer) thresholds of the analytics stage: the bands most football tracking reports use
# (walk < 7.2 km/h, jog 7.2-14.4, running 14.4-19.8, high-speed running 19.8-25.2, sprint > 25.2 km/h;
# e.g. Bradley et al. 2009), accelerations and decelerations at 3 m/s^2 held 0.5 s.
#   courtside stats hawkeye_1_1.football.samples.centroids --config analytics-football
# `courtside serve` / `demo` use it for a football pitch (server.livestats.make_stats_engine).
analytics:
  sprint_mps: 7.0
  sprint_min_s: 1.0
  jog_band_mps: [2.0, 4.0]
  zone_edges_mps: [0.0, 2.0, 4.0, 5.5, 7.0]
  accel_mps2: 3.0
  accel_min_s: 0.5
