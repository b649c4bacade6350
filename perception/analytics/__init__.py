"""Player analytics: the stats engine and heatmaps."""
