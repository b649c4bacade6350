"""The multimodal BEV detection network (the paper's detector), its data, training and inference.

Modules, one block each: ``pillars`` (points -> pillar features -> pseudo-image), ``image_branch``
(ResNet-18-style CNN shared over views + projection onto the BEV ground grid), ``backbone`` (top-down
path + deconvolution up-sampling), ``head`` (centre-based head and decoding), ``losses`` (SECOND's:
focal, smooth-L1, direction), ``network`` (the whole net), ``data`` (frames -> samples, targets),
``train`` (`courtside train detector`), ``detector`` (``BevDetector.step``).

Importing this package does not import torch; the modules do.
"""
