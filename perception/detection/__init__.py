"""Player detection: geometric detector and the multimodal BEV network."""
