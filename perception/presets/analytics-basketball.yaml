# Basketball thresholds of the analytics stage (the built-in defaults: sprint > 6 m/s and "jogging" < 1 m/s as
# the paper's text has them; zones 0-1-2-4-5.5-7 m/s; accelerations at 3 m/s^2 held 0.5 s).
#   courtside stats game.csrec --config analytics-basketball
# `courtside serve` / `demo` use it for a basketball court (server.livestats.make_stats_engine).
# The smoothing: a Savitzky-Golay fit of order 5 (not 3) over the default 1.3 s: basketball's cuts and the box's
# sway carry content above 1 Hz that order 3 takes out (-1.6 % of distance on the simulator's truth; docs/analytics.md).
analytics:
  savgol_order: 5
  sprint_mps: 6.0
  sprint_min_s: 1.0
  jog_band_mps: [0.0, 1.0]
  zone_edges_mps: [0.0, 1.0, 2.0, 4.0, 5.5, 7.0]
  accel_mps2: 3.0
  accel_min_s: 0.5
