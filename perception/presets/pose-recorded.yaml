# Recorded games, where frame rate does not matter: the pose network on all eight mirrored / quarter-turned
# copies of each player's volumes (pose.tta d4, 8x the network time; docs/pose.md, "Test-time augmentation"),
# 1-3 mm better than one pass (docs/bench/history/pose.md, "Session 7"). Add `pose.checkpoint:` for a venue-adapted
# model, e.g. perception/pose/weights/fast_adapted_sidelines.pt.
#   courtside serve --source DIR --perception --config pose-recorded --record game.csrec
pose:
  tta: d4
