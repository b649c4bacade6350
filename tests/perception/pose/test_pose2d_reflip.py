"""scripts/pose2d_reflip.py: the flip fix redone on written poses gives the same labels whatever flips the
poses already carried (so older `courtside pose2d` output can be brought to today's flip fix)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from perception.pose.pose2d_source import flip_left_right, resolve_left_right_by_id
from perception.tools.pose.cli_pose2d import write_pose_json

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "scripts"))
import pose2d_reflip  # noqa: E402


def _frames(rig, exact: np.ndarray, flips: np.ndarray) -> dict:
    """read_ped's layout of one frame: camera -> [(player id, pose)], view v of player p mirrored where
    flips[p, v]."""
    cams = {}
    for v, cam in enumerate(rig.cameras):
        cams[cam.camera_id] = [(p + 1, flip_left_right(exact[p, v]) if flips[p, v] else exact[p, v].copy())
                               for p in range(len(exact))]
    return {0: cams}


@pytest.mark.parametrize("seed", [0, 1])
def test_reflip_does_not_depend_on_the_flips_already_made(rig, skeletons, project_all, seed):
    rng = np.random.default_rng(seed)
    exact = project_all(rig, skeletons).astype(np.float64)
    exact[..., :2] += rng.normal(0, 0.5, exact[..., :2].shape)
    raw_flips = rng.random(exact.shape[:2]) < 0.5  # what MediaPipe mirrored
    older = rng.random(exact.shape[:2]) < 0.5  # what an older flip fix then changed
    raw = _frames(rig, exact, raw_flips)
    written = _frames(rig, exact, raw_flips ^ older)
    a, _ = pose2d_reflip.reflip(raw, rig.cameras, "body")
    b, _ = pose2d_reflip.reflip(written, rig.cameras, "body")
    for cid in a[0]:
        for (pa, xa), (pb, xb) in zip(a[0][cid], b[0][cid], strict=True):
            assert pa == pb and np.allclose(xa, xb)
    # and what it writes is today's flip fix of the raw poses
    poses = {c: np.stack([r[1] for r in rows]) for c, rows in raw[0].items()}
    ids = {c: np.array([r[0] for r in rows]) for c, rows in raw[0].items()}
    today, _ = resolve_left_right_by_id(poses, ids, rig.cameras, "body")
    for cid, rows in a[0].items():
        assert np.allclose(np.stack([r[1] for r in rows]), today[cid])
        assert np.allclose(today[cid], exact[:, [c.camera_id for c in rig.cameras].index(cid)])


def test_read_ped_reads_what_pose2d_writes(tmp_path):
    pose = np.arange(45, dtype=np.float64).reshape(15, 3) / 7.0
    (tmp_path / "cam1").mkdir()
    write_pose_json(tmp_path / "cam1" / "000003_012.json", pose)
    (tmp_path / "cam1" / "notes.txt").write_text("not a pose")
    got = pose2d_reflip.read_ped(tmp_path)
    assert list(got) == [3] and got[3]["cam1"][0][0] == 12
    assert np.allclose(got[3]["cam1"][0][1], pose, atol=0.01)


def test_missing_input_is_one_line(tmp_path, capsys):
    assert pose2d_reflip.main([str(tmp_path), str(tmp_path / "none"), str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pose_2d_ped" in err
