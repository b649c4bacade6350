"""The retro-correction of recorded identities (perception.identity.retro)."""

import numpy as np
import pandas as pd
import pytest

from perception.analytics.batch import batch_stats
from perception.analytics.config import AnalyticsConfig
from perception.errors import ConfigError
from perception.identity.retro import Change, RetroConfig, changes, passing, retro_correct

RATE = 10.0


def _paths(n=200):
    """Two players crossing at frame 80 (0.4 m apart there); b then slows to a walk."""
    t = np.arange(n) / RATE
    a = np.stack([-8.0 + 0.1 * np.arange(n), np.full(n, 0.2)], axis=1)
    b = np.stack([8.0 - 0.1 * np.arange(n), np.full(n, -0.2)], axis=1)
    b[81:] = b[80] + np.stack([-0.05 * np.arange(1, n - 80), np.zeros(n - 81)], axis=1)  # b slows to a walk
    return t, a, b


def _recorded(swap_at=80, undone_at=110, exchange=True):
    """Track 1 follows a, track 2 follows b; the tracker swaps them at the crossing and the identity layer
    gives each track the other's identity from ``undone_at`` (identities 1 and 2)."""
    t, a, b = _paths()
    rows = []
    for k in range(len(t)):
        swapped = swap_at < k
        p1, p2 = (b[k], a[k]) if swapped else (a[k], b[k])  # the positions tracks 1 and 2 report
        late = k >= undone_at if exchange else False
        rows.append((t[k], 2 if (swapped and late) else 1, *p1, 1))
        rows.append((t[k], 1 if (swapped and late) else 2, *p2, 2))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]), a, b


def _distance(df, ident):
    st = batch_stats(df[["t", "player_id", "x", "y"]], AnalyticsConfig(smoothing="none"), rate_hz=RATE,
                     field_size=(28.0, 15.0))
    return st.players[ident].distance_m


def test_an_undone_swap_is_carried_back_to_the_crossing():
    df, a, b = _recorded()
    assert changes(df, RATE) == [Change(110, 1, 1, 2, 2), Change(110, 2, 2, 1, 1)]
    fixed = retro_correct(df, RATE)
    for ident, path in ((1, a), (2, b)):
        mine = fixed[fixed.player_id == ident].sort_values("t")[["x", "y"]].to_numpy()
        off = np.linalg.norm(mine - path, axis=1)
        assert off.max() < 1.0 and (off > 1e-9).sum() <= 6  # on its own player but for the crossing's frames
    truth = float(np.linalg.norm(np.diff(a, axis=0), axis=1).sum())
    assert abs(_distance(fixed, 1) - truth) / truth < 0.01
    assert abs(_distance(df, 1) - truth) / truth > 0.05  # uncorrected: b's walk credited to a for 3 s


def test_an_exchange_without_a_crossing_in_the_window_is_left_alone():
    df, _, _ = _recorded(swap_at=80, undone_at=190)  # 11 s after the crossing: beyond the 10-s window
    fixed = retro_correct(df, RATE)
    pd.testing.assert_frame_equal(fixed.reset_index(drop=True),
                                  df.sort_values(["player_id", "t"], ignore_index=True))
    df2, _, _ = _recorded(exchange=False)
    assert changes(df2, RATE) == []
    assert retro_correct(df2.iloc[:0], RATE).empty


def _scrum(n=200, meet=80, rotated_at=110, back_at=None):
    """Three players meeting at one point at frame ``meet``; the tracker rotates them there (track 1 -> b,
    2 -> c, 3 -> a) and the layer rotates the identities at ``rotated_at`` (and back at ``back_at``)."""
    k = np.arange(n)[:, None]
    paths = {1: np.hstack([-8.0 + 0.1 * k, 0.0 * k]), 2: np.hstack([8.0 - 0.1 * k, 0.1 + 0.0 * k]),
             3: np.hstack([0.0 * k, -8.0 + 0.1 * k])}
    for p, v in ((2, 0.03), (3, 0.2)):  # after the meeting: b walks, c runs
        paths[p][meet + 1:] = paths[p][meet] + v * np.arange(1, n - meet)[:, None] * np.array([[-1.0, 0.0]])
    follows = {1: 2, 2: 3, 3: 1}  # the person each track follows after the meeting
    rows = []
    for f in range(n):
        for tr in (1, 2, 3):
            person = follows[tr] if f > meet else tr
            rotated = f >= rotated_at and (back_at is None or f < back_at)
            rows.append((f / RATE, follows[tr] if rotated else tr, *paths[person][f], tr))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]), paths


def test_a_three_way_change_in_a_scrum_is_carried_back_for_each_track():
    df, paths = _scrum()
    assert [(c.track, c.old, c.new, c.holder) for c in changes(df, RATE)] == [(1, 1, 2, 2), (2, 2, 3, 3), (3, 3, 1, 1)]
    fixed = retro_correct(df, RATE)
    for ident, path in paths.items():
        truth = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        assert abs(_distance(fixed, ident) - truth) / truth < 0.01
        mine = fixed[fixed.player_id == ident].sort_values("t")[["x", "y"]].to_numpy()
        assert len(mine) == len(path) and np.linalg.norm(mine - path, axis=1)[85:].max() < 1e-9
    assert max(abs(_distance(df, i) - float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()))
               / float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for i, p in paths.items()) > 0.05


def test_a_passing_change_is_not_carried_back():
    df, _ = _scrum(rotated_at=110, back_at=125)  # held 1.5 s, under settle_s = 2
    assert [(c.frame, c.track, c.new) for c in changes(df, RATE)] == [(125, 1, 1), (125, 2, 2), (125, 3, 3)]
    never, _ = _scrum(rotated_at=10**6)  # the changes back (lasting) undo the passing ones: as if never made
    pd.testing.assert_frame_equal(retro_correct(df, RATE).reset_index(drop=True),
                                  never.sort_values(["player_id", "t"], ignore_index=True))
    assert len(changes(df, RATE, RetroConfig(settle_s=1.0))) == 6


def test_bad_retro_settings_name_the_key():
    with pytest.raises(ConfigError, match="retro.window_s"):
        RetroConfig(window_s=0)
    with pytest.raises(ConfigError, match="retro.contact_m"):
        RetroConfig(contact_m=-1)
    with pytest.raises(ConfigError, match="retro.brief_s"):
        RetroConfig(brief_s=-1.0)
    with pytest.raises(ConfigError, match="retro.settle_s"):
        RetroConfig(settle_s=-1)


def _exchanged(at=110, back=125, before=0):
    """Tracks 1 and 2 each on their own player throughout (a and b, never within 3 m: no crossing); the layer
    exchanges their identities at ``at`` and back at ``back`` (track 1 holds identity 3 before ``before``)."""
    t, a, b = _paths()
    b = b + np.array([0.0, -3.0])
    rows = []
    for k in range(len(t)):
        wrong = at <= k < back
        rows.append((t[k], (2 if wrong else 1) if k >= before else 3, *a[k], 1))
        rows.append((t[k], 1 if wrong else 2, *b[k], 2))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]), a, b


def test_a_passing_exchange_is_undone_in_the_recorded_samples():
    df, a, b = _exchanged()
    assert passing(df, RATE).tolist() == [1, 2] * 200
    fixed = retro_correct(df, RATE)
    for ident, path in ((1, a), (2, b)):
        mine = fixed[fixed.player_id == ident].sort_values("t")[["x", "y"]].to_numpy()
        assert len(mine) == 200 and np.linalg.norm(mine - path, axis=1).max() < 1e-9
    kept = retro_correct(df, RATE, RetroConfig(undo_passing=False))
    truth = float(np.linalg.norm(np.diff(a, axis=0), axis=1).sum())
    assert abs(_distance(kept, 1) - truth) / truth > 0.03  # left as it was: b's walk for 1.5 s, jumps broken
    assert abs(_distance(fixed, 1) - truth) / truth < 1e-6


def test_a_change_longer_than_the_limit_or_from_a_short_hold_is_not_undone():
    df, _, _ = _exchanged(at=110, back=161)  # 5.1 s, over passing_s = 5: a lasting change (and a lasting one back)
    assert (passing(df, RATE) == df["player_id"].to_numpy()).all()
    df, _, _ = _exchanged(at=110, back=131)  # 2.1 s: over the old limit (settle_s, 2 s)
    assert (passing(df, RATE, RetroConfig(passing_s=None)) == df["player_id"].to_numpy()).all()
    assert (passing(df, RATE) != df["player_id"].to_numpy()).sum() == 42
    df, _, _ = _exchanged(at=110, back=125, before=95)  # identity 1 held 1.5 s before: passing through
    assert (passing(df, RATE) == df["player_id"].to_numpy())[df.track_id.to_numpy() == 1].all()


def test_a_change_kept_to_the_recordings_end_is_lasting():
    df, a, _ = _recorded()
    cut = df[df.t < 11.35]  # the recording ends 0.4 s after the layer's exchange (under settle_s)
    assert changes(cut, RATE, RetroConfig(end_settles=False)) == []
    cfg = RetroConfig()
    assert changes(cut, RATE, cfg) == [Change(110, 1, 1, 2, 2), Change(110, 2, 2, 1, 1)]
    fixed = retro_correct(cut, RATE, cfg)
    mine = fixed[fixed.player_id == 1].sort_values("t")[["x", "y"]].to_numpy()
    assert np.linalg.norm(mine - a[:114], axis=1).max() < 1.0  # on a throughout, the crossing's frames aside
    later = pd.DataFrame([(15.0, 3, 0.0, 5.0, 3)], columns=cut.columns)  # a track seen later: not the end
    assert changes(pd.concat([cut, later], ignore_index=True), RATE, cfg) == []


def _handed_on(n=200, brief=False):
    """Players a and b cross at frame 80 (0.4 m apart) and the tracker swaps them: track 1 (identity 1, a's)
    follows b (who then walks) from there, track 2 (identity 2, b's) follows a. Then identity 1 passes through a third track
    before the layer gives it track 2 at frame 110 (``brief``: at 105). Without ``brief``, track 1 is lost at
    95 and identity 1 goes to track 4, a new track on player d standing 5 m away, from 95 to 109 (track 4 never
    meets track 2). With ``brief``, track 1 is lost at 100 and identity 1 goes for 0.4 s (100-104) to track 3,
    a new track on player e, who passes 0.7 m from a just then; track 3 takes a new identity 5 at 105."""
    k = np.arange(n)
    a = np.stack([-8.0 + 0.1 * k, np.full(n, 0.2)], axis=1)
    b = np.stack([8.0 - 0.1 * np.minimum(k, 80) - 0.02 * np.clip(k - 80, 0, None), np.full(n, -0.2)], axis=1)
    d = np.stack([np.zeros(n), np.full(n, 5.0)], axis=1)  # b walks after the crossing, d stands
    e = np.stack([2.0 + 0.1 * (k - 100), 0.9 + 0.2 * np.clip(k - 104, 0, None)], axis=1)
    lost, change = (100, 105) if brief else (95, 110)
    rows = []
    for f in range(n):
        if f < lost:
            rows.append((f / RATE, 1, *(b[f] if f > 80 else a[f]), 1))
        rows.append((f / RATE, 1 if f >= change else 2, *(a[f] if f > 80 else b[f]), 2))
        if brief and f >= 100:
            rows.append((f / RATE, 1 if f < change else 5, *e[f], 3))
        if not brief and f >= 95:
            rows.append((f / RATE, 1 if f < change else 4, *d[f], 4))
    df = pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])
    return df.sort_values(["t", "track_id"], ignore_index=True), a


def _track2_ids(fixed, f0, f1):
    s = fixed[(fixed.track_id == 2) & (fixed.t > f0 / RATE - 1e-6) & (fixed.t < f1 / RATE - 1e-6)]
    return set(s.player_id.tolist())


ON = RetroConfig(earlier_holders=True)  # the default (stated, as the tests below compare it with the old rule)


def test_a_change_whose_holder_never_met_the_track_is_carried_back_through_an_earlier_holder():
    df, a = _handed_on()
    old = retro_correct(df, RATE, RetroConfig(earlier_holders=False))
    assert _track2_ids(old, 81, 110) == {2}  # left as it was: identity 2 on a for 2.9 s
    assert changes(df, RATE, ON)[0] == Change(110, 2, 2, 1, 4, (1,), False)
    fixed = retro_correct(df, RATE, ON)
    assert _track2_ids(fixed, 81, 110) == {1}  # carried back to the crossing with track 1
    mine = fixed[fixed.player_id == 1].sort_values("t")
    assert len(mine) == 200 and np.linalg.norm(mine[["x", "y"]].to_numpy() - a, axis=1).max() < 1.0
    truth = float(np.linalg.norm(np.diff(a, axis=0), axis=1).sum())
    assert abs(_distance(fixed, 1) - truth) / truth < 0.01
    assert abs(_distance(old, 1) - truth) / truth > 0.05  # b's and d's paths and the jumps between


def test_a_brief_holder_is_tried_after_the_identitys_own_earlier_track():
    df, a = _handed_on(brief=True)
    ch = changes(df, RATE, ON)[0]
    assert (ch.frame, ch.track, ch.old, ch.new, ch.holder, ch.earlier, ch.brief) == (105, 2, 2, 1, 3, (1,), True)
    for cfg in (RetroConfig(earlier_holders=False), RetroConfig(earlier_holders=True, brief_s=0.0)):  # the holder's contact at 104
        assert _track2_ids(retro_correct(df, RATE, cfg), 81, 104) == {2}
    fixed = retro_correct(df, RATE, ON)
    assert _track2_ids(fixed, 81, 105) == {1}  # back to the crossing with track 1 at frame 80
    mine = fixed[fixed.player_id == 1].sort_values("t")
    frames = np.round(mine.t.to_numpy() * RATE).astype(int)
    assert np.linalg.norm(mine[["x", "y"]].to_numpy() - a[frames], axis=1).max() < 1.0


def test_a_change_lasting_only_by_the_recordings_end_can_be_kept_to_its_holder():
    df, _ = _handed_on(brief=True)
    cut = df[df.t < 10.75]  # the recording ends 0.2 s after track 2 takes identity 1 (under settle_s)
    old = RetroConfig(earlier_holders=True, earlier_at_end=True)
    assert _track2_ids(retro_correct(cut, RATE, old), 81, 105) == {1}  # through the earlier track
    assert changes(cut, RATE, ON)[0].earlier == ()  # no earlier holders: only its own holder, track 3
    assert _track2_ids(retro_correct(cut, RATE, ON), 81, 104) == {2}  # the holder's contact at 104 alone
    assert changes(df, RATE, ON)[0].earlier == (1,)  # a change that lasts on its own keeps them


def _side_by_side(n=200, swap_at=60, undone_at=110):
    """a and b walk side by side (0.4 m apart; 0.2 m at ``swap_at``, where the tracker swaps them; 1.2 m in
    frames 80-86; 0.3 m at frame 95); the layer exchanges identities 1 and 2 at ``undone_at``."""
    sep = np.full(n, 0.4)
    sep[swap_at], sep[80:87], sep[95] = 0.2, 1.2, 0.3
    x = 0.1 * np.arange(n)
    a, b = np.stack([x, sep / 2], axis=1), np.stack([x, -sep / 2], axis=1)
    rows = []
    for k in range(n):
        swapped, late = k > swap_at, k >= undone_at
        p1, p2 = (b[k], a[k]) if swapped else (a[k], b[k])
        rows.append((k / RATE, 2 if swapped and late else 1, *p1, 1))
        rows.append((k / RATE, 1 if swapped and late else 2, *p2, 2))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])


@pytest.mark.parametrize("slack_s, first", [(0.0, 96), (1.0, 61), (0.5, 96)])
def test_contact_slack_carries_a_change_through_a_short_drift_apart(slack_s, first):
    """Without slack the crossing is the closest approach after the 0.7-s drift past contact_m (frame 95); with
    1 s of slack the contact goes on through it, back to the swap at frame 60 (0.5 s is shorter than the drift)."""
    fixed = retro_correct(_side_by_side(), RATE, RetroConfig(contact_slack_s=slack_s))
    t1 = fixed[(fixed.track_id == 1) & (fixed.player_id == 2)]
    assert int(round(t1.t.min() * RATE)) == first


def _crossed_then_exchanged(at=110, back=135):
    """Players a and b cross at frame 80 (0.4 m apart; b then walks) and the tracker keeps each on its own track;
    the layer exchanges identities 1 and 2 at ``at`` and takes it back at ``back`` (procedural 403: 2.4 s)."""
    t, a, b = _paths()
    rows = []
    for k in range(len(t)):
        wrong = at <= k < back
        rows.append((t[k], 2 if wrong else 1, *a[k], 1))
        rows.append((t[k], 1 if wrong else 2, *b[k], 2))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]), a, b


def test_passing_s_undoes_a_longer_exchange_the_layer_took_back():
    df, a, b = _crossed_then_exchanged()  # 2.5 s wrong: over settle_s, under passing_s = 3
    old = retro_correct(df, RATE, RetroConfig(passing_s=None))  # settle_s's 2 s: carried back to the crossing
    fixed = retro_correct(df, RATE)  # the default: passing_s = 3
    errs = {}
    for ident, path in ((1, a), (2, b)):
        mine = fixed[fixed.player_id == ident].sort_values("t")[["x", "y"]].to_numpy()
        assert len(mine) == 200 and np.linalg.norm(mine - path, axis=1).max() < 1e-9
        truth = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        errs[ident] = abs(_distance(old, ident) - truth) / truth
    assert max(errs.values()) > 0.02  # the old limit: off by more than the 2 % goal
    assert (retro_correct(df, RATE, RetroConfig(passing_s=2.0)).to_numpy() == old.to_numpy()).all()


def _rotated(back=158):
    """Three tracks on their own players throughout, never within 5 m (no crossing); the layer rotates their
    identities 1 -> 2 -> 3 at frame 110 and back at ``back`` (procedural 603: 4.8 s, tracks 5-13 m apart)."""
    t, a, _ = _paths()
    rows = []
    for k in range(len(t)):
        wrong = 110 <= k < back
        for tr in (1, 2, 3):
            rows.append((t[k], (tr % 3) + 1 if wrong else tr, a[k, 0], a[k, 1] + 6.0 * tr, tr))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])


def test_the_default_passing_s_undoes_a_4_8_s_rotation_among_tracks_that_never_met():
    df = _rotated()
    right = df["track_id"].to_numpy()  # each track's own identity
    assert (passing(df, RATE) == right).all()  # the default, 5 s
    assert (passing(df, RATE, RetroConfig(passing_s=3.0)) != right).sum() == 3 * 48  # session 24's limit: kept
    fixed = retro_correct(df, RATE)
    assert (fixed.player_id.to_numpy() == fixed.track_id.to_numpy()).all() and len(fixed) == len(df)
    assert (passing(_rotated(back=161), RATE) != _rotated(back=161)["track_id"].to_numpy()).sum() == 3 * 51


def test_passing_s_is_the_hold_needed_before_and_after_too():
    df, _, _ = _exchanged(at=110, back=135, before=85)  # identity 1 held 2.5 s before the change: under 3
    ids = passing(df, RATE, RetroConfig(passing_s=3.0))
    assert (ids == df["player_id"].to_numpy())[df.track_id.to_numpy() == 1].all()
    df, _, _ = _exchanged(at=110, back=135)
    assert (passing(df, RATE, RetroConfig(passing_s=3.0)) == passing(df, RATE, RetroConfig(settle_s=3.0))).all()
    assert (passing(df, RATE, RetroConfig(passing_s=3.0)) != df["player_id"].to_numpy()).sum() == 50


def test_a_bad_passing_s_names_the_key():
    with pytest.raises(ConfigError, match="retro.passing_s"):
        RetroConfig(passing_s=-0.5)
    assert RetroConfig().passing_limit_s == 5.0 and RetroConfig(passing_s=0.0).passing_limit_s == 0.0
    assert RetroConfig(settle_s=1.5, passing_s=None).passing_limit_s == 1.5


def _taken_over(n=200):
    """Players a and b cross at frame 80 (0.4 m apart) and the tracker swaps them: track 1 (identity 1) follows b,
    who turns away on a curve, until it ends at 109; track 2 (identity 2) follows a. The layer gives track 2
    identity 1 at 110 and identity 2 to a new track 3 on b at 116 (procedural 97: no crossing with a new track)."""
    k = np.arange(n)
    a = np.stack([-8.0 + 0.1 * k, np.full(n, 0.2)], axis=1)
    b = np.stack([8.0 - 0.1 * k, np.full(n, -0.2)], axis=1)
    turn = np.clip(k - 80, 0, None) * 0.1
    b[:, 1] -= 1.5 * np.sin(turn / 1.5) ** 2 * 4  # b curves away after the crossing
    rows = []
    for f in range(n):
        if f < 110:
            rows.append((f / RATE, 1, *(b[f] if f > 80 else a[f]), 1))
        rows.append((f / RATE, 1 if f >= 110 else 2, *(a[f] if f > 80 else b[f]), 2))
        if f >= 116:
            rows.append((f / RATE, 2, *b[f], 3))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]), a, b


def test_give_holder_gives_the_holders_samples_the_tracks_old_identity():
    df, a, b = _taken_over()
    old = retro_correct(df, RATE, RetroConfig(give_holder=False))
    new = retro_correct(df, RATE)  # the default: give_holder on
    for fixed in (old, new):  # identity 1 carried back to the crossing either way
        mine = fixed[fixed.player_id == 1].sort_values("t")[["x", "y"]].to_numpy()
        assert len(mine) == 200 and np.linalg.norm(mine - a, axis=1).max() < 1.0
    kept = old[old.player_id == 2]
    assert not ((kept.t > 8.05) & (kept.t < 11.55)).any()  # off: identity 2 has a hole 8.1-11.5 s
    two = new[new.player_id == 2].sort_values("t")
    at = np.round(two.t.to_numpy() * RATE).astype(int)
    assert len(two) == 200 - 6 and np.linalg.norm(two[["x", "y"]].to_numpy() - b[at], axis=1).max() < 1e-9  # b's
    # path throughout (track 1's samples 81-109 given identity 2), but the 6 frames 110-115 that no track saw
    truth = float(np.linalg.norm(np.diff(b, axis=0), axis=1).sum())
    assert abs(_distance(new, 2) - truth) / truth < abs(_distance(old, 2) - truth) / truth


def test_give_holder_is_for_the_changes_own_holder_unless_give_earlier():
    df, _ = _handed_on()  # the crossing is with identity 1's earlier track 1, not its holder (track 4)
    early = (df.track_id == 1) & (df.t > 8.05)  # track 1's samples 81-94, on b after the crossing

    def track1(fixed):
        return set(fixed[(fixed.track_id == 1) & (fixed.t > 8.05)].player_id.tolist())

    assert early.sum() == 14
    assert track1(retro_correct(df, RATE)) == set()  # the default: dropped (identity 1 is track 2's there)
    assert track1(retro_correct(df, RATE, RetroConfig(give_earlier=True))) == {2}
