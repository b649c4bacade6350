"""Peer trackers run in the same evaluation harness (each in its own process when its pins clash)."""
