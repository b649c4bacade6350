# The tracking benchmark's accuracy setting (docs/bench/history/tracking.md, "Session 3, part 2"): the trained re-id
# CNN (perception/tracking/weights/reid.pt) as the appearance encoder, with the memory-bank hold chosen for it
# on the tuning seeds. About 30-55 ms more CPU per basketball frame than the default colour histogram.
#   courtside serve --perception --config tracking-cnn      courtside demo --config tracking-cnn
tracking:
  encoder: cnn
  bank_hold_m: 0.3
