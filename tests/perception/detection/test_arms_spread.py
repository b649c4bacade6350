"""A player with arms spread is one box (the simulator's arms-out poses, span up to the body's)."""

from __future__ import annotations

import numpy as np

from perception.detection import make_detector
from perception.geometry.courts import get_court
from perception.sim.simulator import SimConfig, Simulator
from perception.skeleton import J


def test_players_with_arms_spread_stay_one_box():
    sim = Simulator(SimConfig(players=10, seconds=3.0, seed=5, rate_hz=5.0, render_images=False, pose2d=False,
                              body_motion="poses:arms_out@1.0"))
    court = get_court(sim.rig.court)
    det = make_detector("geometric", sim.rig, court)
    spread, counts = 0, []
    for frame, gt in sim.frames():
        boxes = det.step(frame).boxes.reshape(-1, 7)
        gxy = np.asarray(gt.boxes)[:, :2]
        nearest = np.argmin(np.linalg.norm(boxes[:, None, :2] - gxy[None], axis=2), axis=1)
        for g, (box, jt) in enumerate(zip(gt.boxes, gt.joints, strict=True)):
            if np.linalg.norm(jt[J["l_wrist"]] - jt[J["r_wrist"]]) < 1.5 or abs(box[0]) > court.half_length:
                continue
            spread += 1
            counts.append(int((np.linalg.norm(boxes[:, :2] - box[:2], axis=1) < 1.3)[nearest == g].sum()))
    assert spread >= 20  # the scene has arms spread to test
    assert max(counts) == 1 and min(counts) == 1
