"""3D pose per player: PointVoxel, triangulation, training."""
