"""The shipped checkpoint follows the 2D source: MediaPipe 2D gets the network trained with it."""

from perception.pose.config import PoseConfig
from perception.pose.estimator import make_pose_estimator, shipped_checkpoint
from perception.sim.rig import preset_rig


def test_mediapipe_2d_picks_the_mediapipe_trained_fast_model():
    assert shipped_checkpoint("fast").name == "fast.pt"
    assert shipped_checkpoint("fast", "mediapipe").name == "fast_mediapipe.pt"
    assert shipped_checkpoint("full", "mediapipe").name == "full.pt"  # none trained with MediaPipe: the usual
    cfg = PoseConfig(pose2d_source="mediapipe")
    est = make_pose_estimator(cfg, preset_rig("basketball-4"))
    assert est.model.path.name == "fast_mediapipe.pt"
    assert make_pose_estimator(PoseConfig(), preset_rig("basketball-4")).model.path.name == "fast.pt"
