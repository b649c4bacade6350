"""The packaged CMU motion capture (perception/sim/motions): a real clip parses and retargets, and the
training motions never include a held-out test or the validation subject."""

from __future__ import annotations

import gzip
import re
import shutil

import numpy as np
import pytest

from perception.errors import SensorFileError
from perception.sim.body_motion import (
    CMU_DIR,
    CMU_TEST_SUBJECTS,
    CMU_TRAIN_SUBJECTS,
    CMU_VAL_SUBJECTS,
    bone_lengths,
    bvh_clip,
    load_cmu,
    parse_body_motion,
    retarget,
)
from perception.sim.bvh import _index, bvh_body15, read_bvh, write_bvh
from perception.skeleton import BONES, J

_CLIP = CMU_DIR / "test" / "06_14.bvh"  # subject 06, basketball: crossover dribble, shoot
_P = [p for p, _ in BONES]
_C = [c for _, c in BONES]


def test_a_cmu_basketball_clip_parses_at_30_hz_with_human_bones():
    bvh = read_bvh(_CLIP)
    assert bvh.frames == 120 and bvh.frame_time == pytest.approx(1 / 30, abs=1e-4)
    x = bvh_body15(bvh) / 100.0  # cm -> m
    bones = np.linalg.norm(x[:, _C] - x[:, _P], axis=2)
    assert bones.std(axis=0).max() < 0.01  # a rigid skeleton: bones keep their length
    b = dict(zip(("spine", "head", "shoulder", "upper_arm", "forearm", "hip", "thigh", "shin"),
                 np.median(bones, axis=0)[:8], strict=True))
    assert 0.40 < b["thigh"] < 0.55 and 0.40 < b["shin"] < 0.55 and 0.22 < b["upper_arm"] < 0.35
    assert 0.22 < b["forearm"] < 0.32 and 0.35 < b["spine"] < 0.55
    assert (x[:, J["nose"], 2] > x[:, J["mid_hip"], 2] + 0.5).all()  # the file's y-up made z-up: head above hips


def test_a_cmu_clip_retargets_onto_each_players_bones():
    clip = bvh_clip(_CLIP)
    assert clip.subject == "06" and clip.rate_hz == pytest.approx(30.0, abs=0.01) and len(clip.dirs) == 120
    lengths = bone_lengths(1.95)
    y = np.stack([retarget(d, float(lift), lengths, np.array([2.0, 1.0]), 0.3)
                  for d, lift in zip(clip.dirs, clip.lift, strict=True)])
    np.testing.assert_allclose(np.linalg.norm(y[:, _C] - y[:, _P], axis=2), np.broadcast_to(lengths, (120, 14)),
                               atol=1e-9)
    feet = y[:, [J["l_ankle"], J["r_ankle"]], 2].min(axis=1)
    assert np.median(feet) == pytest.approx(0.076, abs=0.01)  # standing on the floor most of the time
    assert (y[:, J["r_wrist"], 2] > y[:, J["nose"], 2]).any()  # the shot: a hand above the head
    assert (y[:, J["nose"], 2] > 1.55).all()  # upright all through (the dip before the shot: 1.59, the neck 1.46)


def test_training_motions_exclude_the_test_subjects():
    assert not set(CMU_TRAIN_SUBJECTS) & set(CMU_TEST_SUBJECTS)
    on_disk = {p.stem.split("_")[0] for p in (CMU_DIR / "train").glob("*.bvh*")}
    assert on_disk == set(CMU_TRAIN_SUBJECTS)
    assert {p.stem.split("_")[0] for p in (CMU_DIR / "test").glob("*.bvh")} == set(CMU_TEST_SUBJECTS)
    bank, _ = parse_body_motion("cmu:train+poses:crouch@0.7")
    subjects = {c.subject for c in bank.clips}
    assert subjects == set(CMU_TRAIN_SUBJECTS) | {"crouch"}


def test_a_test_subject_in_the_training_folder_is_refused(tmp_path):
    shutil.copy(CMU_DIR / "train" / "07_01.bvh.gz", tmp_path / "07_01.bvh.gz")
    shutil.copy(_CLIP, tmp_path / "06_14.bvh")
    with pytest.raises(SensorFileError, match=r"06_14\.bvh: subject 06 is not a CMU train subject"):
        load_cmu("train", tmp_path)


def test_a_truncated_cmu_file_names_the_file_in_one_line(tmp_path):
    text = _CLIP.read_text()
    bad = tmp_path / "06_99.bvh"
    bad.write_text(text[: len(text) // 2])
    with pytest.raises(SensorFileError) as exc:
        parse_body_motion(f"bvh:{tmp_path}")
    msg = str(exc.value)
    assert "06_99.bvh" in msg and "expected 120 frames" in msg and "\n" not in msg


_VAL_CLIP = CMU_DIR / "val" / "131_03.bvh"  # subject 131 (3dsMax-friendly rig): start, hop, stop
_CMU_UNIT_M = 2.54 / 100 / 0.45  # CMU's ASF length unit: (1 / 0.45) inch = 0.0564 m


def test_the_validation_subject_is_kept_apart_from_train_and_test():
    assert len({*CMU_TRAIN_SUBJECTS, *CMU_VAL_SUBJECTS, *CMU_TEST_SUBJECTS}) == 9
    assert {p.stem.split("_")[0] for p in (CMU_DIR / "val").glob("*.bvh")} == set(CMU_VAL_SUBJECTS)
    bank, _ = parse_body_motion("cmu:val@1.0")
    assert {c.subject for c in bank.clips} == {"131"} and len(bank.clips) == 3


@pytest.mark.parametrize(("split", "name"), [("train", "131_01.bvh"), ("val", "07_01.bvh.gz"), ("val", "06_14.bvh"),
                                             ("val", "135_04.bvh.gz"), ("test", "94_13.bvh.gz")])
def test_each_split_refuses_another_splits_subject(tmp_path, split, name):
    src = CMU_DIR / {"131": "val", "06": "test"}.get(name.split("_")[0], "train")
    shutil.copy(src / name, tmp_path / name)
    with pytest.raises(SensorFileError, match=rf"{re.escape(name)}: subject \d+ is not a CMU {split} subject"):
        load_cmu(split, tmp_path)


def test_the_3dsmax_rig_of_the_validation_subject_gives_human_bones():
    bvh = read_bvh(_VAL_CLIP)
    names = {k: bvh.names[v] for k, v in _index(bvh).items()}
    assert names["l_shoulder"] == "LeftShoulder" and names["l_hip"] == "LeftHip" and names["r_elbow"] == "RightElbow"
    x = bvh_body15(bvh) * _CMU_UNIT_M
    bones = np.linalg.norm(x[:, _C] - x[:, _P], axis=2)
    assert bones.std(axis=0).max() < 0.01
    b = dict(zip(("spine", "head", "shoulder", "upper_arm", "forearm", "hip", "thigh", "shin"),
                 np.median(bones, axis=0)[:8], strict=True))
    assert 0.35 < b["thigh"] < 0.55 and 0.35 < b["shin"] < 0.55 and 0.22 < b["upper_arm"] < 0.35
    assert 0.15 < b["shoulder"] < 0.25  # half the shoulder width: the upper arm's root, not the collar bone's
    hop = x[:, J["l_ankle"], 2].max() - np.median(x[:, J["l_ankle"], 2])
    assert hop > 0.1  # the hop lifts the feet


def test_a_rig_with_a_collar_bone_named_leftshoulder_keeps_leftarm(tmp_path):
    names = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot", "Spine", "Head",
             "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm",
             "RightHand"]
    parents = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 7, 9, 10, 11, 7, 13, 14, 15]
    offsets = np.ones((len(names), 3))
    write_bvh(tmp_path / "a.bvh", names, parents, offsets, np.zeros((2, 6 + 3 * (len(names) - 1))), 1 / 30)
    idx = _index(read_bvh(tmp_path / "a.bvh"))
    assert idx["l_shoulder"] == names.index("LeftArm") and idx["r_shoulder"] == names.index("RightArm")


_DAZ_CLIP = CMU_DIR / "train" / "135_07.bvh.gz"  # subject 135 (DAZ-friendly rig, gzip): karate side kicks


def test_the_daz_rig_of_the_new_training_subjects_gives_human_bones_and_a_kick():
    bvh = read_bvh(_DAZ_CLIP)
    names = {k: bvh.names[v] for k, v in _index(bvh).items()}
    assert names["l_shoulder"] == "lShldr" and names["l_knee"] == "lShin" and names["r_hip"] == "rThigh"
    assert bvh.frame_time == pytest.approx(1 / 30, abs=1e-4) and bvh.frames == 369
    x = bvh_body15(bvh) / 100.0  # cm -> m
    bones = np.linalg.norm(x[:, _C] - x[:, _P], axis=2)
    assert bones.std(axis=0).max() < 0.01
    b = dict(zip(("spine", "head", "shoulder", "upper_arm", "forearm", "hip", "thigh", "shin"),
                 np.median(bones, axis=0)[:8], strict=True))
    assert 0.3 < b["thigh"] < 0.55 and 0.35 < b["shin"] < 0.55 and 0.22 < b["upper_arm"] < 0.35
    assert 0.08 < b["shoulder"] < 0.25  # half the shoulder width at lShldr (the upper arm); lCollar is 0.03 m out
    ankle = x[:, [J["l_ankle"], J["r_ankle"]], 2].max(axis=1)
    assert (ankle > x[:, J["mid_hip"], 2] + 0.3).any()  # a side kick lifts a foot above the hips


def test_the_new_training_subjects_play_in_cmu_train_only():
    bank, _ = parse_body_motion("cmu:train@1.0")
    assert {"94", "135"} <= {c.subject for c in bank.clips}
    assert sum(c.subject in ("94", "135") for c in bank.clips) == 15


def test_a_gzip_bvh_reads_like_the_plain_file_and_a_broken_one_names_itself(tmp_path):
    plain = CMU_DIR / "train" / "07_01.bvh.gz"
    (tmp_path / "07_01.bvh").write_bytes(gzip.decompress(plain.read_bytes()))
    a, b = read_bvh(plain), read_bvh(tmp_path / "07_01.bvh")
    assert a.names == b.names and np.array_equal(a.motion, b.motion)
    m = a.motion[:3]
    write_bvh(tmp_path / "w.bvh.gz", a.names, list(a.parents), a.offsets, m, a.frame_time, a.channels, a.end_sites)
    assert (tmp_path / "w.bvh.gz").read_bytes()[:2] == b"\x1f\x8b"
    np.testing.assert_allclose(read_bvh(tmp_path / "w.bvh.gz").motion, m, atol=1e-4)
    (tmp_path / "bad.bvh.gz").write_bytes(b"\x1f\x8b not really gzip")
    with pytest.raises(SensorFileError) as exc:
        read_bvh(tmp_path / "bad.bvh.gz")
    assert "bad.bvh.gz" in str(exc.value) and "cannot read" in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("path", [CMU_DIR / "train" / "07_01.bvh.gz",  # iClone Motion Dummy (CC_Base_Hip)
                                  CMU_DIR / "train" / "135_07.bvh.gz",  # DAZ-friendly (hip below lThigh)
                                  _VAL_CLIP])  # 3dsMax-friendly, CMU's own skeleton (Hips 9 cm above LeftHip)
def test_every_rig_retargets_to_the_body_models_pelvis(path):
    from perception.sim.bodies import SEGMENTS

    clip = bvh_clip(path)
    y = np.stack([retarget(d, 0.0, bone_lengths(1.85), np.zeros(2), 0.0) for d in clip.dirs[::5]])
    width = np.linalg.norm(y[:, J["l_hip"]] - y[:, J["r_hip"]], axis=1)
    off = np.linalg.norm(y[:, J["mid_hip"]] - 0.5 * (y[:, J["l_hip"]] + y[:, J["r_hip"]]), axis=1)
    assert np.abs(width - 2 * SEGMENTS["hip"] * 1.85).max() < 0.01  # 0.204 m; the root as mid-hip gave 0.114
    assert off.max() < 0.01  # the root as mid-hip: 0.023 (iClone), 0.031 (DAZ), 0.084 m (3dsMax) off the hips


def _nose_in_trunk(y: np.ndarray) -> np.ndarray:
    """(F, 2) nose - neck forward of the chest and along the trunk (mid-hip -> neck), metres."""
    d = y[:, J["nose"]] - y[:, J["neck"]]
    spine = y[:, J["neck"]] - y[:, J["mid_hip"]]
    spine /= np.linalg.norm(spine, axis=1, keepdims=True)
    chest = np.cross(y[:, J["l_shoulder"]] - y[:, J["r_shoulder"]], spine)
    chest /= np.linalg.norm(chest, axis=1, keepdims=True)
    return np.stack([np.einsum("fa,fa->f", d, chest), np.einsum("fa,fa->f", d, spine)], axis=1)


@pytest.mark.parametrize("path", [CMU_DIR / "train" / "07_01.bvh.gz",  # iClone: head End Site 45 deg up-forward
                                  CMU_DIR / "train" / "135_07.bvh.gz",  # DAZ-friendly: End Site up-forward
                                  _VAL_CLIP])  # 3dsMax-friendly: End Site straight up
def test_every_rig_retargets_to_the_body_models_nose(path):
    from perception.sim.bodies import SEGMENTS

    clip = bvh_clip(path)
    y = np.stack([retarget(d, 0.0, bone_lengths(1.85), np.zeros(2), 0.0) for d in clip.dirs[::5]])
    fwd, up = np.median(_nose_in_trunk(y), axis=0)
    # the body model: 0.102 m forward, 0.157 m up; the End-Site rule gave 131_03 0.056 / 0.178 (07_01 0.087 / 0.161,
    # 135_07 0.114 / 0.146); now 0.100 / 0.158, 0.101 / 0.157, 0.088 / 0.163 (karate: the head turns against the chest)
    assert abs(fwd - SEGMENTS["head_fwd"] * 1.85) < 0.015 and abs(up - SEGMENTS["head_up"] * 1.85) < 0.015


def test_the_nose_turns_with_the_head_joint():
    bvh = read_bvh(CMU_DIR / "train" / "07_01.bvh.gz")
    head = _index(bvh)["head"]
    col = sum(len(c) for c in bvh.channels[:head])
    yaw = col + next(k for k, c in enumerate(bvh.channels[head]) if c.lower() == "yrotation")  # about the head's bone
    turned = read_bvh(CMU_DIR / "train" / "07_01.bvh.gz")
    turned.motion[10, yaw] += 40.0
    a, b = bvh_body15(bvh), bvh_body15(turned)
    np.testing.assert_allclose(np.delete(a, J["nose"], 1), np.delete(b, J["nose"], 1))  # only the nose moves
    moved = np.linalg.norm(a[:, J["nose"]] - b[:, J["nose"]], axis=1)
    assert moved[10] > 2.0 and np.delete(moved, 10).max() < 0.5  # cm: one frame's head turned (median: barely)
