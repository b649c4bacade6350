"""Shipped detection weights (bev_small.pt: see docs/detection.md for the command that made it)."""
