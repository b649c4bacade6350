"""Multi-player tracking: Kalman model, affinities, appearance memory bank, association, regain."""
