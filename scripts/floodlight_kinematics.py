"""Run floodlight's kinematics models on position arrays (runs inside floodlight's own virtualenv).

    /tmp/fl/bin/python scripts/floodlight_kinematics.py IN.npz OUT.npz

IN.npz: for each case KEY, ``KEY/xy`` (T, 2N) positions (x1, y1, x2, y2, ...) and ``KEY/rate`` (frame rate).
OUT.npz: for each case and method, ``KEY/METHOD/speed`` (T, N) m/s and ``KEY/METHOD/distance`` (N,) m.
Methods: floodlight's VelocityModel / DistanceModel with central and backward differences, on raw
positions and after floodlight's butterworth_lowpass (defaults: order 3, 1 Hz) and savgol_lowpass
(defaults: window 5, order 3).
"""

from __future__ import annotations

import sys

import numpy as np
from floodlight import XY
from floodlight.models.kinematics import DistanceModel, VelocityModel
from floodlight.transforms.filter import butterworth_lowpass, savgol_lowpass


def main(src: str, dst: str) -> int:
    data = np.load(src)
    keys = sorted({k.rsplit("/", 1)[0] for k in data.files})
    out = {}
    for key in keys:
        xy = XY(data[f"{key}/xy"], framerate=float(data[f"{key}/rate"]))
        variants = {"raw": xy, "butterworth": butterworth_lowpass(xy), "savgol": savgol_lowpass(xy)}
        for vname, v in variants.items():
            for diff in ("central", "backward"):
                vm = VelocityModel()
                vm.fit(v, difference=diff)
                dm = DistanceModel()
                dm.fit(v, difference=diff)
                name = f"{key}/floodlight-{vname}-{diff}"
                out[f"{name}/speed"] = vm.velocity().property
                out[f"{name}/distance"] = np.nansum(dm.distance_covered().property, axis=0)
        print(f"floodlight: {key} done", file=sys.stderr)
    np.savez(dst, **out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
