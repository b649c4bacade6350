"""Tracklet relabelling of recorded identities (perception.identity.tracklets) and the contact appearance
test (perception.identity.contact_swaps)."""

import numpy as np
import pandas as pd
import pytest

from perception.errors import ConfigError
from perception.identity.contact_swaps import ContactAppearance
from perception.identity.tracklets import TrackletConfig, relabel_tracklets, tracklet_ids

RATE = 10.0


def _two_tracks(n=200, meet=60, wrong=(30, 110), jump_at=None):
    """Track 1 follows one player the whole time (identity 1, but the layer gave it identity 3 in frames
    ``wrong``); track 2 walks a parallel line (identity 2) and comes within 0.5 m of track 1 at ``meet``."""
    rows = []
    for k in range(n):
        x1 = -8.0 + 0.08 * k
        y2 = 3.0 - 2.5 * np.exp(-((k - meet) / 4.0) ** 2)  # 0.5 m from track 1 at the meeting
        if jump_at is not None and k >= jump_at:
            x1 += 4.0  # the tracker moved track 1 onto someone 4 m away
        ident = 3 if wrong[0] <= k < wrong[1] else 1
        rows.append((k / RATE, ident, x1, 0.0, 1))
        rows.append((k / RATE, 2, x1, y2, 2))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])


def _ids(df, track):
    return df[df.track_id == track].sort_values("t").player_id.to_numpy()


def test_a_tracklet_takes_the_identity_it_settled_on():
    df = _two_tracks(meet=10)  # the contact is before the wrong stretch: one tracklet from 1.0 s to the end
    out = relabel_tracklets(df, RATE)
    ids = _ids(out, 1)
    assert (ids[11:] == 1).all()  # the stretch after the contact carries the settled identity
    assert (_ids(out, 2) == 2).all()


def test_a_contact_stops_the_relabel_without_appearance():
    df = _two_tracks(meet=60)  # a contact inside the wrong stretch: the part before it may be someone else
    out = relabel_tracklets(df, RATE)
    ids = _ids(out, 1)
    assert (ids[30:60] == 3).all() and (ids[61:] == 1).all()


def test_the_appearance_keeps_a_contact_of_the_same_people_in_one_tracklet():
    df = _two_tracks(meet=60)
    rng = np.random.default_rng(0)
    base = {1: rng.normal(size=16), 2: rng.normal(size=16)}
    feats = {(k, tid): base[tid] + 0.05 * rng.normal(size=16) for k in range(200) for tid in (1, 2)
             if abs(k - 60) > 3}
    look = ContactAppearance(feats, RATE)
    assert look.same(1, 2, 60) is True
    out = relabel_tracklets(df, RATE, same=look.same)
    assert (_ids(out, 1)[20:] == 1).all()  # carried back 10 s before identity 1 was taken (frame 110)


def test_the_appearance_sees_a_swap_and_knows_when_it_cannot_tell():
    rng = np.random.default_rng(1)
    base = {1: rng.normal(size=16), 2: rng.normal(size=16)}
    feats = {}
    for k in range(100):
        for tid in (1, 2):
            who = tid if k < 50 else 3 - tid  # the tracks swapped people at frame 50
            feats[(k, tid)] = base[who] + 0.05 * rng.normal(size=16)
    look = ContactAppearance(feats, RATE)
    assert look.same(1, 2, 50) is False
    assert look.same(1, 2, 99) is None  # nothing after the last frame
    assert ContactAppearance({}, RATE).same(1, 2, 10) is None


def test_a_jump_cuts_the_track():
    df = _two_tracks(meet=10, jump_at=100)
    key = tracklet_ids(df.sort_values(["t", "track_id"], ignore_index=True), RATE)
    assert len(np.unique(key)) == 6  # each track (both move 4 m at frame 100): to the contact, to the jump, after
    out = relabel_tracklets(df, RATE)
    assert (_ids(out, 1)[30:100] == 3).all()  # the jump stops the settled identity there


def test_no_identity_ends_up_on_two_tracks_in_one_frame():
    df = _two_tracks(meet=10, wrong=(30, 200))  # never settles back: nothing to carry
    df.loc[(df.track_id == 2) & (df.t >= 15.0), "player_id"] = 1  # track 2 holds identity 1 late on
    out = relabel_tracklets(df, RATE)
    assert not out.duplicated(["t", "player_id"]).any()
    assert relabel_tracklets(df.iloc[:0], RATE).empty


def test_bad_settings_name_the_key():
    with pytest.raises(ConfigError, match="retro.tracklets.contact_m"):
        TrackletConfig(contact_m=0)
    with pytest.raises(ConfigError, match="retro.tracklets.settle_s"):
        TrackletConfig(settle_s=-1)
