"""Evaluation: TrackEval adapters, pose metrics, benchmark runner."""
