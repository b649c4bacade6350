"""BVH (Biovision Hierarchy) motion capture: a small reader, forward kinematics and the body-15 joints.

    bvh = read_bvh("motions/06_01.bvh")          # BvhMotion: hierarchy + channels (F, C), frame time
    pos = bvh.positions()                          # (F, J, 3) joint positions, the file's axes and units
    clip = bvh_clip(bvh, rate_hz=30)               # perception.sim.body_motion.Clip (body-15 bone directions)

The format: ``HIERARCHY`` then nested ``ROOT``/``JOINT`` blocks, each with an ``OFFSET x y z`` (its
position relative to its parent at rest) and ``CHANNELS n <names>``, ``End Site`` leaves; then ``MOTION``,
``Frames: F``, ``Frame Time: dt`` and F lines of the channel values in hierarchy order. A joint's local
transform is its offset plus the position channels (root), rotated by the rotation channels applied in
the order listed (intrinsic: R = R_c1 R_c2 R_c3, degrees); world = parent world ∘ local.

Body-15 from a BVH skeleton (names matched without a ``prefix:``, ``_`` or a ``CC_Base_`` prefix and
case-insensitively: CMU, Mixamo and Character Creator spellings): hips = LeftUpLeg /
RightUpLeg (L_Thigh, LeftHip, lThigh); knees = LeftLeg / RightLeg (L_Calf, LeftKnee, lShin); ankles = LeftFoot /
RightFoot (L_Foot, LeftAnkle); shoulders = LeftArm / RightArm (L_Upperarm, lShldr: CMU's DAZ-friendly release;
LeftShoulder only in a rig without LeftArm: CMU's 3dsMax-friendly release); elbows = LeftForeArm / RightForeArm (L_Forearm, LeftElbow); wrists =
LeftHand / RightHand (L_Hand, LeftWrist); neck = the midpoint of the shoulders; nose (the BVH has none) = the point fixed in the Head
joint's frame that over the clip sits, in the median, where the body model puts it (0.085 H along the trunk, 0.055 H
forward of the neck; H from the clip's legs): the rigs' Head joints and End Sites sit differently (the End Site
straight up in CMU's own skeleton, up-forward in the iClone and DAZ rigs), and a rule on the End Site put 131's nose
56 mm forward of the neck and 178 up (the model: 102, 157); mid-hip = the midpoint of the hips,
as in the simulator's body model (not the root joint: ``Hips``/``hip`` sits 2 cm above the hip joints in the iClone
rig, 3 cm below in the DAZ-friendly one and 9 cm above in CMU's own skeleton, the 3dsMax-friendly release; kept, the
retargeted pelvis took that tilt and narrowed, to 11 cm for the latter). Axes: BVH y-up becomes the
court's z-up by the cyclic permutation (x, y, z) -> (z, x, y), which keeps handedness.

A file named ``*.gz`` is read gzip-compressed. Raises ``SensorFileError`` (one line naming the file and the
reason) on a file that does not parse.
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from perception.errors import SensorFileError
from perception.sim.bodies import SEGMENTS
from perception.skeleton import NUM_JOINTS, J

__all__ = ["BvhMotion", "read_bvh", "parse_bvh", "bvh_body15", "write_bvh"]

_ALIASES = {
    "l_hip": ("leftupleg", "leftthigh", "lhip", "lthigh", "lefthip"),
    "r_hip": ("rightupleg", "rightthigh", "rhip", "rthigh", "righthip"),
    "l_knee": ("leftleg", "leftshin", "lknee", "lcalf", "leftknee", "lshin"),
    "r_knee": ("rightleg", "rightshin", "rknee", "rcalf", "rightknee", "rshin"),
    "l_ankle": ("leftfoot", "leftankle", "lankle", "lfoot"), "r_ankle": ("rightfoot", "rightankle", "rankle", "rfoot"),
    # "leftshoulder" last: the clavicle in rigs that have a LeftArm, the upper arm in CMU's 3dsMax-friendly rig
    "l_shoulder": ("leftarm", "leftupperarm", "lshoulder", "lupperarm", "lshldr", "leftshoulder"),
    "r_shoulder": ("rightarm", "rightupperarm", "rshoulder", "rupperarm", "rshldr", "rightshoulder"),
    "l_elbow": ("leftforearm", "leftlowerarm", "lelbow", "lforearm", "leftelbow"),
    "r_elbow": ("rightforearm", "rightlowerarm", "relbow", "rforearm", "rightelbow"),
    "l_wrist": ("lefthand", "leftwrist", "lwrist", "lhand"), "r_wrist": ("righthand", "rightwrist", "rwrist", "rhand"),
    "head": ("head",),
}
_LEG = (("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("r_hip", "r_knee"), ("r_knee", "r_ankle"))  # both legs' bones


@dataclass
class BvhMotion:
    """A parsed BVH file."""

    path: str  # where it came from (for messages)
    names: list[str]  # joint names in hierarchy order
    parents: np.ndarray  # (J,) parent index, -1 for the root
    offsets: np.ndarray  # (J, 3) rest offsets from the parent
    channels: list[list[str]]  # per joint its channel names ("Xposition", "Zrotation", ...)
    end_sites: dict[int, np.ndarray]  # joint index -> offset of its End Site
    motion: np.ndarray  # (F, C) channel values, hierarchy order
    frame_time: float  # seconds per frame

    @property
    def frames(self) -> int:
        return int(self.motion.shape[0])

    def positions(self, frames: np.ndarray | None = None, end_sites: bool = False) -> np.ndarray:
        """(F, J, 3) world joint positions (file axes and units); with ``end_sites`` also (F, J, 3) of each
        joint's end site (NaN where it has none) stacked after: (F, 2J, 3)."""
        pos, rot = self.kinematics(frames)
        if not end_sites:
            return pos
        ends = np.full(pos.shape, np.nan)
        for j, off in self.end_sites.items():
            ends[:, j] = pos[:, j] + np.einsum("fab,b->fa", rot[:, j], off)
        return np.concatenate([pos, ends], axis=1)

    def kinematics(self, frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics: (F, J, 3) world joint positions and (F, J, 3, 3) world rotations (file axes)."""
        m = self.motion if frames is None else self.motion[np.asarray(frames)]
        F, nj = len(m), len(self.names)
        rot = np.zeros((F, nj, 3, 3))
        pos = np.zeros((F, nj, 3))
        col = 0
        for j in range(nj):
            chans = self.channels[j]
            vals = m[:, col:col + len(chans)]
            col += len(chans)
            local_t = np.broadcast_to(self.offsets[j], (F, 3)).copy()
            order, angles = "", []
            for k, c in enumerate(chans):
                axis, kind = c[0].upper(), c[1:].lower()
                if kind == "position":
                    local_t[:, "XYZ".index(axis)] += vals[:, k]
                else:
                    order += axis
                    angles.append(vals[:, k])
            local_r = (Rotation.from_euler(order, np.stack(angles, 1), degrees=True).as_matrix()
                       if order else np.broadcast_to(np.eye(3), (F, 3, 3)))
            p = self.parents[j]
            if p < 0:
                rot[:, j], pos[:, j] = local_r, local_t
            else:
                rot[:, j] = rot[:, p] @ local_r
                pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", rot[:, p], local_t)
        return pos, rot


def _fail(path: str, reason: str):
    raise SensorFileError(path, reason)


def _parse_hierarchy(tok: list[str], path: str) -> tuple[int, list, list, list, list, dict]:
    """The HIERARCHY tokens: (index of the MOTION token, names, parents, offsets, channels, end sites)."""
    names, parents, offsets, channels, ends = [], [], [], [], {}
    stack: list[int] = []
    i, in_end = 1, False
    while i < len(tok) and tok[i].upper() != "MOTION":
        t = tok[i].upper()
        if t in ("ROOT", "JOINT"):
            names.append(tok[i + 1])
            parents.append(stack[-1] if stack else -1)
            offsets.append(np.zeros(3))
            channels.append([])
            i += 2
        elif t == "END":  # End Site
            in_end = True
            i += 2
        elif t == "{":
            if not in_end:
                stack.append(len(names) - 1)
            i += 1
        elif t == "}":
            if in_end:
                in_end = False
            else:
                stack.pop()
            i += 1
        elif t == "OFFSET":
            v = np.array([float(x) for x in tok[i + 1:i + 4]])
            if in_end:
                ends[stack[-1]] = v
            else:
                offsets[-1] = v
            i += 4
        elif t == "CHANNELS":
            n = int(tok[i + 1])
            channels[-1] = tok[i + 2:i + 2 + n]
            i += 2 + n
        else:
            _fail(path, f"unexpected token '{tok[i]}' in the HIERARCHY")
    if i >= len(tok):
        _fail(path, "no MOTION section")
    if stack or not names:
        _fail(path, "unbalanced braces or no joints in the HIERARCHY")
    return i, names, parents, offsets, channels, ends


def _check_channels(channels: list[list[str]], path: str) -> None:
    for c in channels:
        for name in c:
            if len(name) < 2 or name[0].upper() not in "XYZ" or name[1:].lower() not in ("position", "rotation"):
                _fail(path, f"unknown channel '{name}'")


def parse_bvh(text: str, path: str = "<bvh>") -> BvhMotion:
    """Parse BVH text (see the module docstring). Raises SensorFileError naming ``path``."""
    tok = text.split()
    if not tok or tok[0].upper() != "HIERARCHY":
        _fail(path, "not a BVH file (no HIERARCHY header)")
    try:
        i, names, parents, offsets, channels, ends = _parse_hierarchy(tok, path)
        frames = int(tok[i + 2])
        frame_time = float(tok[i + 5])
        values = np.array(tok[i + 6:], dtype=np.float64)
    except (IndexError, ValueError) as exc:
        _fail(path, f"malformed BVH ({exc})")
    n_ch = sum(len(c) for c in channels)
    if frames <= 0 or n_ch == 0 or values.size != frames * n_ch:
        _fail(path, f"MOTION has {values.size} values, expected {frames} frames x {n_ch} channels")
    if not frame_time > 0:
        _fail(path, f"Frame Time must be > 0, got {frame_time}")
    _check_channels(channels, path)
    return BvhMotion(path, names, np.array(parents), np.array(offsets), [list(c) for c in channels], ends,
                     values.reshape(frames, n_ch), frame_time)


def read_bvh(path: str | Path) -> BvhMotion:
    """Read a BVH file (``*.gz``: gzip-compressed). Raises SensorFileError (missing, unreadable or not parseable)."""
    path = Path(path)
    try:
        if path.suffix.lower() == ".gz":
            text = gzip.decompress(path.read_bytes()).decode("utf-8", errors="strict")
        else:
            text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError, EOFError) as exc:
        raise SensorFileError(path, f"cannot read: {exc}") from None
    return parse_bvh(text, str(path))


def _index(bvh: BvhMotion) -> dict[str, int]:
    low = {}
    for k, n in enumerate(bvh.names):
        key = n.split(":")[-1].lower().replace("_", "")
        low.setdefault(key.removeprefix("ccbase"), k)
    out = {}
    for key, names in _ALIASES.items():
        k = next((low[n] for n in names if n in low), None)
        if k is None:
            _fail(bvh.path, f"no joint for {key} (looked for {', '.join(names)})")
        out[key] = k
    return out


def bvh_body15(bvh: BvhMotion, frames: np.ndarray | None = None) -> np.ndarray:
    """(F, 15, 3) body-15 joints in z-up axes (file units) of a BVH motion (module docstring)."""
    idx = _index(bvh)
    pos, rot = bvh.kinematics(frames)
    pos = pos[..., [2, 0, 1]]  # y-up -> z-up
    out = np.zeros((len(pos), NUM_JOINTS, 3))
    for key, k in idx.items():
        if key != "head":
            out[:, J[key]] = pos[:, k]
    out[:, J["mid_hip"]] = 0.5 * (out[:, J["l_hip"]] + out[:, J["r_hip"]])  # the body model's (module docstring)
    out[:, J["neck"]] = 0.5 * (out[:, J["l_shoulder"]] + out[:, J["r_shoulder"]])
    out[:, J["nose"]] = _nose(out, pos[:, idx["head"]], rot[:, idx["head"]][:, [2, 0, 1]])
    return out


def _nose(out: np.ndarray, head: np.ndarray, head_rot: np.ndarray) -> np.ndarray:
    """(F, 3) the nose: the point fixed in the Head joint's frame (``head_rot``: (F, 3, 3), rows in z-up axes)
    that, on average over the clip, sits where the body model puts it: 0.085 H along the trunk (mid-hip -> neck)
    and 0.055 H forward of the neck (``SEGMENTS`` head_up / head_fwd), H from the clip's leg length."""
    neck = out[:, J["neck"]]
    spine = _unit(neck - out[:, J["mid_hip"]])
    chest = _unit(np.cross(out[:, J["l_shoulder"]] - out[:, J["r_shoulder"]], spine))
    legs = [np.linalg.norm(out[:, J[a]] - out[:, J[b]], axis=1) for a, b in _LEG]
    height = 0.5 * float(np.median(sum(legs))) / (SEGMENTS["thigh"] + SEGMENTS["shin"])
    target = neck + height * (SEGMENTS["head_up"] * spine + SEGMENTS["head_fwd"] * chest)
    local = np.einsum("fba,fb->fa", head_rot, target - head)  # R^T (target - head): the head's frame
    return head + np.einsum("fab,b->fa", head_rot, np.median(local, axis=0))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def write_bvh(path: str | Path, names: list[str], parents: list[int], offsets: np.ndarray, motion: np.ndarray,
              frame_time: float, channels: list[list[str]] | None = None,
              end_sites: dict[int, np.ndarray] | None = None, decimals: int = 4) -> None:
    """Write a BVH. Without ``channels`` the root has 6 (Xposition Yposition Zposition Zrotation Yrotation
    Xrotation) and every other joint 3 (Zrotation Yrotation Xrotation); a leaf gets its ``end_sites`` offset
    (zero when not given). Values are written with ``decimals`` places (trailing zeros dropped); a ``*.gz``
    path is written gzip-compressed (no time stamp: the same motion gives the same bytes)."""
    if channels is None:
        channels = [["Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"] if p < 0 else
                    ["Zrotation", "Yrotation", "Xrotation"] for p in parents]
    ends = end_sites or {}
    children = {k: [c for c, p in enumerate(parents) if p == k] for k in range(len(names))}
    lines = ["HIERARCHY"]

    def block(k: int, depth: int) -> None:
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parents[k] < 0 else 'JOINT'} {names[k]}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {' '.join(f'{v:.5f}' for v in offsets[k])}")
        lines.append(f"{pad}  CHANNELS {len(channels[k])} {' '.join(channels[k])}")
        for c in children[k]:
            block(c, depth + 1)
        if not children[k]:
            end = ends.get(k, np.zeros(3))
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET {' '.join(f'{v:.5f}' for v in end)}",
                          pad + "  }"])
        lines.append(pad + "}")

    block(0, 0)
    lines += ["MOTION", f"Frames: {len(motion)}", f"Frame Time: {frame_time:.7f}"]
    lines += [" ".join(_short(v, decimals) for v in row) for row in np.asarray(motion)]
    data = ("\n".join(lines) + "\n").encode("utf-8")
    path = Path(path)
    path.write_bytes(gzip.compress(data, 9, mtime=0) if path.suffix.lower() == ".gz" else data)


def _short(v: float, decimals: int) -> str:
    """``v`` with ``decimals`` places, trailing zeros (and a bare ``-0``) dropped."""
    t = f"{v:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if t in ("-0", "") else t
