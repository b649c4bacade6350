"""Camera model, 3D boxes, court definitions."""
