"""PointVoxel networks: V2V-style 3D encoder-decoders (``full``) and a plane-projection variant (``fast``).

``full`` (VoxelPose's V2V layout, sized for a 2-core CPU by ``NetConfig``): per input modality an
encoder — front conv (``front_kernel``^3, stride ``stem_stride``) -> residual block -> encoder-decoder
(skip, max-pool -> residual, skip, max-pool -> two residual blocks, transposed conv up + skip -> residual,
transposed conv up + skip) — then the features of both modalities are concatenated and a fusion V2V net
gives 15 joint heatmaps at R^3 (a transposed conv back to R when the stem strides by 2).

``fast`` (Faster-VoxelPose style): the input volume (occupancy and/or the back-projected heatmaps as
channels) is max-projected onto the xy, xz and yz planes; one small 2D U-Net per plane gives 15 maps;
the 3D heatmap is their broadcast sum ``V_j(x, y, z) = A_j(x, y) + B_j(x, z) + C_j(y, z)``. With
``point_features="depth"`` each plane sees more of the points than their silhouette (``depth_planes``): the
nearest and farthest occupied voxel along the projected axis (two depth maps a plane, six in all, so an arm
in front of the chest shows) and the occupied fraction along it.

With ``heat_skip`` (default) the back-projected heatmaps are added to the output logits with a learnable
gain and the last layers start at zero, so an untrained net already gives the heatmaps' own soft-argmax
(close to triangulation) and training learns a residual; this is what makes a few hundred CPU steps
enough. Points-only nets have no skip.

Both end in ``soft_argmax``: ``p = softmax(beta * V_j)`` over the voxels, joint = sum_x p(x) * centre(x);
its entropy ``H_j = -sum p log p`` is the uncertainty used by the unsupervised entropy gate.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from perception.pose.config import NetConfig
from perception.skeleton import NUM_JOINTS

__all__ = ["soft_argmax", "PointVoxelNet", "PlaneNet", "build_net", "count_parameters", "V2VNet", "max_over", "uses_skip",
           "depth_planes", "point_channels", "with_point_features", "fold_batch_norms"]


def soft_argmax(logits: torch.Tensor, cube_m: float, beta: float = 100.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Expected voxel centre of ``softmax(beta * V)`` per joint.

    Args:
        logits: (B, J, R, R, R) heatmaps (axis order x, y, z).
        cube_m: cube edge; voxel centres are ``linspace(-L/2, L/2, R)`` per axis (relative to the centre).
        beta: softmax sharpness.

    Returns:
        joints (B, J, 3) relative to the cube centre, and the entropy (B, J) of each joint's distribution.
    """
    B, J, R = logits.shape[:3]
    flat = (logits * beta).reshape(B, J, -1)
    top = flat.detach().amax(dim=-1, keepdim=True)
    # unnormalised softmax, one exp per voxel (p = e / s); exponents below -87 are clamped so that e stays a
    # normal float32 (>= 1.6e-38, a relative change below float rounding): denormals make the CPU ~10x slower
    e = torch.exp((flat - top).clamp_(min=-87.0))
    s = e.sum(dim=-1)
    # H = -sum p log p = log s + top - sum p * flat
    entropy = torch.log(s) + top[..., 0] - torch.linalg.vecdot(e, flat) / s
    axis = torch.linspace(-cube_m / 2, cube_m / 2, R, dtype=logits.dtype, device=logits.device)
    ex = e.reshape(B, J, R, R * R).sum(-1)  # marginals: one pass over the volume for x, one for (y, z)
    eyz = e.reshape(B, J, R, R, R).sum(2)
    x = (ex * axis).sum(-1) / s
    y = (eyz.sum(-1) * axis).sum(-1) / s
    z = (eyz.sum(-2) * axis).sum(-1) / s
    return torch.stack([x, y, z], dim=-1), entropy


def uses_skip(cfg: NetConfig) -> bool:
    """Whether the network adds the back-projected heatmaps to its logits (``heat_skip``)."""
    return cfg.heat_skip and cfg.mode in ("heatmaps", "both")


def _init_skip(net: nn.Module, last: list[nn.Module]) -> None:
    """With the heatmap skip, start as ``logits = heatmaps``: zero the last layers, a learnable skip gain."""
    if uses_skip(net.cfg):
        net.skip_gain = nn.Parameter(torch.ones(1))
        for layer in last:
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)


def _heat_skip(net: nn.Module, out: torch.Tensor, heatmaps: torch.Tensor) -> torch.Tensor:
    return torch.addcmul(out, net.skip_gain, heatmaps) if uses_skip(net.cfg) else out


class Res3d(nn.Module):
    """Residual block: conv3-BN-ReLU-conv3-BN plus a (1^3 conv) skip, ReLU."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.body = nn.Sequential(nn.Conv3d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm3d(cout),
                                  nn.ReLU(inplace=True), nn.Conv3d(cout, cout, 3, padding=1, bias=False),
                                  nn.BatchNorm3d(cout))
        self.skip = nn.Identity() if cin == cout else nn.Sequential(nn.Conv3d(cin, cout, 1, bias=False),
                                                                    nn.BatchNorm3d(cout))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.body(x) + self.skip(x))


class V2VNet(nn.Module):
    """V2V encoder-decoder: res, skip / pool, res, skip / pool, 2 res / up + skip, res / up + skip."""

    def __init__(self, cin: int, widths: tuple[int, int, int], cout: int):
        super().__init__()
        a, b, c = widths
        self.inp = Res3d(cin, a)
        self.down1 = nn.Sequential(nn.MaxPool3d(2), Res3d(a, b))
        self.down2 = nn.Sequential(nn.MaxPool3d(2), Res3d(b, c), Res3d(c, c))
        self.up2 = nn.Sequential(nn.ConvTranspose3d(c, b, 2, stride=2), nn.BatchNorm3d(b), nn.ReLU(inplace=True))
        self.res2 = Res3d(b, b)
        self.up1 = nn.Sequential(nn.ConvTranspose3d(b, a, 2, stride=2), nn.BatchNorm3d(a), nn.ReLU(inplace=True))
        self.out = nn.Conv3d(a, cout, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        s0 = self.inp(x)
        s1 = self.down1(s0)
        y = self.down2(s1)
        y = self.res2(self.up2(y) + s1)
        y = self.up1(y) + s0
        return self.out(y)


class Encoder3d(nn.Module):
    """Front conv (stride 1 or 2) + V2V encoder-decoder -> features at R / stride."""

    def __init__(self, cin: int, cfg: NetConfig):
        super().__init__()
        c0, c1, c2, c3 = cfg.channels
        k = cfg.front_kernel
        self.front = nn.Sequential(nn.Conv3d(cin, c0, k, stride=cfg.stem_stride, padding=k // 2, bias=False),
                                   nn.BatchNorm3d(c0), nn.ReLU(inplace=True))
        self.v2v = V2VNet(c0, (c1, c2, c3), c1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.v2v(self.front(x)))


class PointVoxelNet(nn.Module):
    """The ``full`` PointVoxel network: per-modality V2V encoders, concatenation, fusion V2V -> 15 heatmaps."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        c0, c1 = cfg.channels[:2]
        self.point_enc = Encoder3d(1, cfg) if cfg.mode in ("points", "both") else None
        self.heat_enc = Encoder3d(NUM_JOINTS, cfg) if cfg.mode in ("heatmaps", "both") else None
        n_in = c1 * (2 if cfg.mode == "both" else 1)
        f = cfg.fusion_channels
        widths = (f, f, f) if f > 0 else tuple(cfg.channels[1:4])  # 0: a full V2V (the paper's Fusion-Net)
        f = widths[0]
        if cfg.stem_stride == 2:
            self.fusion = V2VNet(n_in, widths, f)
            self.head = nn.Sequential(nn.ConvTranspose3d(f, c0, 2, stride=2), nn.BatchNorm3d(c0),
                                      nn.ReLU(inplace=True), nn.Conv3d(c0, NUM_JOINTS, 1))
        else:
            self.fusion = V2VNet(n_in, widths, NUM_JOINTS)
            self.head = nn.Identity()
        _init_skip(self, [self.head[-1] if cfg.stem_stride == 2 else self.fusion.out])

    def forward(self, occupancy: torch.Tensor, heatmaps: torch.Tensor) -> torch.Tensor:
        """occupancy (B, 1, R, R, R), heatmaps (B, 15, R, R, R) -> logits (B, 15, R, R, R)."""
        feats = []
        if self.point_enc is not None:
            feats.append(self.point_enc(occupancy))
        if self.heat_enc is not None:
            feats.append(self.heat_enc(heatmaps))
        out = self.head(self.fusion(torch.cat(feats, dim=1)))
        return _heat_skip(self, out, heatmaps)


class UNet2d(nn.Module):
    """A small 2D U-Net (two poolings) for one projection plane."""

    def __init__(self, cin: int, widths: tuple[int, int, int], cout: int):
        super().__init__()
        a, b, c = widths

        def block(i: int, o: int) -> nn.Sequential:
            return nn.Sequential(nn.Conv2d(i, o, 3, padding=1, bias=False), nn.BatchNorm2d(o), nn.ReLU(inplace=True),
                                 nn.Conv2d(o, o, 3, padding=1, bias=False), nn.BatchNorm2d(o), nn.ReLU(inplace=True))

        self.e0, self.e1, self.e2 = block(cin, a), block(a, b), block(b, c)
        self.pool = nn.MaxPool2d(2)
        self.u2 = nn.ConvTranspose2d(c, b, 2, stride=2)
        self.d1 = block(2 * b, b)
        self.u1 = nn.ConvTranspose2d(b, a, 2, stride=2)
        self.d0 = block(2 * a, a)
        self.out = nn.Conv2d(a, cout, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        s0 = self.e0(x)
        s1 = self.e1(self.pool(s0))
        y = self.e2(self.pool(s1))
        y = self.d1(torch.cat([self.u2(y), s1], 1))
        y = self.d0(torch.cat([self.u1(y), s0], 1))
        return self.out(y)


def max_over(x: torch.Tensor, dim: int) -> torch.Tensor:
    """``x.amax(dim)``, exactly, faster on the CPU for the inner axes of a volume.

    torch's CPU ``amax`` over a short inner axis (the last or second-last of (B, C, X, Y, Z)) is several
    times slower than an element-wise maximum of the two halves, repeated; the outermost volume axis
    (``dim == 2``) keeps ``amax``.
    """
    if dim == 2 or x.shape[dim] < 2:
        return x.amax(dim=dim)
    while x.shape[dim] > 1:
        n = x.shape[dim]
        h = n // 2
        m = torch.maximum(x.narrow(dim, 0, h), x.narrow(dim, n - h, h))  # an odd n keeps its middle element
        x = m if n % 2 == 0 else torch.cat([m, x.narrow(dim, h, 1)], dim)
    return x.squeeze(dim)


def point_channels(cfg: NetConfig) -> int:
    """Channels a plane's U-Net gets from the points (0 without the point modality)."""
    if cfg.mode not in ("points", "both"):
        return 0
    return 4 if cfg.point_features == "depth" else 1


def depth_planes(occ: torch.Tensor, silhouettes: list[torch.Tensor]) -> list[torch.Tensor]:
    """Per plane (xy, xz, yz) of an occupancy volume (B, 1, X, Y, Z): its silhouette (the given max-projection),
    the nearest and the farthest occupied voxel along the projected axis (``(R - k) / R`` of the first occupied
    index k, ``(k + 1) / R`` of the last; 0 where the ray is empty) and the occupied fraction along it:
    (B, 4, ., .) each."""
    R = occ.shape[-1]
    ramp = torch.arange(1, R + 1, dtype=occ.dtype, device=occ.device) / R
    out = []
    for sil, dim in zip(silhouettes, (4, 3, 2), strict=True):
        shape = [1, 1, 1, 1, 1]
        shape[dim] = R
        w = ramp.reshape(shape)
        far = max_over(occ * w, dim)
        near = max_over(occ * w.flip(dim), dim)
        out.append(torch.cat([sil, near, far, occ.mean(dim)], dim=1))
    return out


class PlaneNet(nn.Module):
    """The ``fast`` variant: max-projections on the xy, xz, yz planes, one 2D U-Net each, broadcast sum."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        cin = point_channels(cfg) + (NUM_JOINTS if cfg.mode in ("heatmaps", "both") else 0)
        widths = tuple(cfg.channels[1:4])
        self.planes = nn.ModuleList([UNet2d(cin, widths, NUM_JOINTS) for _ in range(3)])
        _init_skip(self, [p.out for p in self.planes])

    def plane_maps(self, occupancy: torch.Tensor, heatmaps: torch.Tensor, project=None, channels_last: bool = False,
                   nets=None, heat_columns: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The three planes' maps (B, 15, X, Y), (B, 15, X, Z), (B, 15, Y, Z) (``project``: a function giving
        a volume's xy, xz, yz max-projections at once, e.g. `perception.pose.fused.max_planes`;
        ``channels_last``: the U-Nets' inputs in that memory layout, which oneDNN's CPU convolutions run
        faster on; ``nets``: the three U-Nets to run instead of ``self.planes``, e.g. their
        `fold_batch_norms` copies; the values are the same to float rounding; ``heat_columns``: the heatmaps
        are 0 outside their inner columns, ``project(heatmaps, heat_columns)`` reads only those)."""
        parts = []  # max-projected per modality, then concatenated (the same as projecting the concatenation)
        if self.cfg.mode in ("points", "both"):
            parts.append((occupancy, 0))
        if self.cfg.mode in ("heatmaps", "both"):
            parts.append((heatmaps, heat_columns))
        if project is None:
            planes = [[max_over(t, 4), max_over(t, 3), max_over(t, 2)] for t, _ in parts]
        else:
            planes = [list(project(t, c) if c else project(t)) for t, c in parts]
        if self.cfg.mode in ("points", "both") and self.cfg.point_features == "depth":
            planes[0] = depth_planes(occupancy, planes[0])
        fmt = torch.channels_last if channels_last else torch.contiguous_format
        a, b, c = (net(torch.cat([p[k] for p in planes], dim=1).contiguous(memory_format=fmt))
                   for k, net in enumerate(self.planes if nets is None else nets))
        return a, b, c

    def forward(self, occupancy: torch.Tensor, heatmaps: torch.Tensor) -> torch.Tensor:
        """occupancy (B, 1, R, R, R), heatmaps (B, 15, R, R, R) -> logits (B, 15, R, R, R)."""
        a, b, c = self.plane_maps(occupancy, heatmaps)  # (B, 15, X, Y), (B, 15, X, Z), (B, 15, Y, Z)
        out = (a[..., :, :, None] + b[..., :, None, :]).add_(c[..., None, :, :])
        return _heat_skip(self, out, heatmaps)


def fold_batch_norms(module: nn.Module) -> nn.Module:
    """An inference copy of ``module`` (eval mode, no gradients) with every Conv2d followed by a BatchNorm2d in
    one of its ``nn.Sequential`` blocks made one convolution, the batch norm's running statistics folded into
    its weights and a bias (``torch.nn.utils.fusion.fuse_conv_bn_eval``): the eval-mode output to float
    rounding, one pass over each activation fewer. ``module`` itself is not changed."""
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    out = copy.deepcopy(module).eval()
    for seq in [m for m in out.modules() if isinstance(m, nn.Sequential)]:
        layers, kept = list(seq), []
        for layer in layers:
            if isinstance(layer, nn.BatchNorm2d) and kept and isinstance(kept[-1], nn.Conv2d):
                kept[-1] = fuse_conv_bn_eval(kept[-1], layer)
            else:
                kept.append(layer)
        for key in list(seq._modules):
            del seq._modules[key]
        for k, layer in enumerate(kept):
            seq.add_module(str(k), layer)
    return out.requires_grad_(False)


def build_net(cfg: NetConfig) -> nn.Module:
    """The network of a ``NetConfig`` (``full`` -> PointVoxelNet, ``fast`` -> PlaneNet)."""
    cfg.validate()
    return PointVoxelNet(cfg) if cfg.variant == "full" else PlaneNet(cfg)


def with_point_features(net: nn.Module, cfg: NetConfig) -> nn.Module:
    """A ``fast`` net of shape ``cfg`` started from ``net`` (the same shape but its point features): every
    weight copied, the first convolutions' new point channels zero, so it computes what ``net`` did."""
    new = build_net(cfg)
    old_state, state = net.state_dict(), new.state_dict()
    n_old = point_channels(net.cfg)
    for key, value in old_state.items():
        if key not in state:
            raise ValueError(f"with_point_features: {key} has no counterpart in the new net")
        if state[key].shape == value.shape:
            state[key] = value.clone()
        elif key.endswith("e0.0.weight") and n_old == 1 and state[key].shape[0] == value.shape[0]:
            # (out, points + heatmaps, 3, 3): the silhouette's and the heatmaps' weights kept, new ones zero
            w = torch.zeros_like(state[key])
            w[:, 0] = value[:, 0]
            w[:, point_channels(cfg):] = value[:, 1:]
            state[key] = w
        else:
            raise ValueError(f"with_point_features: {key} is {tuple(value.shape)}, not {tuple(state[key].shape)}")
    new.load_state_dict(state)
    return new


def count_parameters(net: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in net.parameters() if p.requires_grad)
