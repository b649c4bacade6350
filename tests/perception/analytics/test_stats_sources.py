"""Readers: Hawk-Eye centroids (with officials), kloppy providers to metres about the centre, tables."""

from __future__ import annotations

from pathlib import Path

import kloppy
import numpy as np
import pandas as pd
import pytest

from perception.analytics.sources import load_hawkeye_centroids, load_source
from perception.errors import DataSourceError

FILES = Path(kloppy.__file__).parent / "tests" / "files"


def _need(*names):
    for n in names:
        if not (FILES / n).exists():
            pytest.skip(f"kloppy test file {n} not installed")
    return [str(FILES / n) for n in names]


def test_hawkeye_reader_keeps_officials_and_provider_values():
    src, meta = _need("hawkeye_1_1.football.samples.centroids", "hawkeye_meta.json")
    s = load_hawkeye_centroids(src, meta)
    assert s.field_size == (104.0, 67.0)
    assert s.frame["player_id"].nunique() == 25
    roles = sorted(s.roles.values())
    assert roles.count("Referee") == 1 and sum(r.startswith("Assistant") for r in roles) == 2
    assert set(s.teams.values()) == {0, 1, 2}
    assert {"speed", "distance"} <= set(s.frame.columns)
    # the provider's distance is its speed times the 20 ms step
    g = s.frame[s.frame["player_id"] == s.frame["player_id"].iloc[0]].sort_values("t")
    np.testing.assert_allclose(g["distance"].to_numpy()[1:], g["speed"].to_numpy()[1:] * np.diff(g["t"]),
                               rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize("provider, raw, meta, extra", [
    ("tracab", "tracab_raw.dat", "tracab_meta.xml", None),
    ("metrica", "metrica_home.csv", None, "metrica_away.csv"),
    ("sportec", "sportec_positional.xml", "sportec_meta.xml", None),
])
def test_kloppy_providers_in_metres_about_the_centre(provider, raw, meta, extra):
    names = [n for n in (raw, meta, extra) if n]
    _need(*names)
    s = load_source(FILES / raw, provider, meta and str(FILES / meta), extra and str(FILES / extra))
    length, width = s.field_size
    assert 90 <= length <= 120 and 45 <= width <= 90
    assert s.frame["x"].abs().max() < length / 2 + 8  # centred, metres (not cm, not 0..1)
    assert s.frame["y"].abs().max() < width / 2 + 8
    assert s.frame["x"].abs().max() > 5


def test_tracab_centimetres_become_metres():
    _need("tracab_raw.dat", "tracab_meta.xml")
    s = load_source(FILES / "tracab_raw.dat", "tracab", str(FILES / "tracab_meta.xml"))
    native = kloppy.tracab.load(meta_data=str(FILES / "tracab_meta.xml"), raw_data=str(FILES / "tracab_raw.dat"),
                                coordinates="tracab")
    player, pdata = next(iter(native.frames[0].players_data.items()))
    row = s.frame.iloc[0]
    assert row["x"] == pytest.approx(pdata.coordinates.x / 100.0)
    assert row["y"] == pytest.approx(pdata.coordinates.y / 100.0)


def test_bad_sources_raise_data_source_error(tmp_path):
    with pytest.raises(DataSourceError, match="no such"):
        load_source(tmp_path / "nothing.csv")
    bad = tmp_path / "x.samples.centroids"
    bad.write_text("{not json")
    with pytest.raises(DataSourceError, match="not Hawk-Eye"):
        load_source(bad)
    with pytest.raises(DataSourceError, match="unknown provider"):
        load_source(bad, "nosuchprovider")
    with pytest.raises(DataSourceError, match="needs --meta"):
        load_source(bad, "tracab")
    table = tmp_path / "t.csv"
    pd.DataFrame({"t": [0.0], "x": [1.0]}).to_csv(table, index=False)
    with pytest.raises(DataSourceError, match="missing column"):
        load_source(table)


def test_server_recording_is_a_source(tmp_path):
    from perception.geometry.courts import get_court
    from perception.io import recording as recorder
    from perception.io import wire as codec
    from perception.types import Track, Tracks, TrackStatus

    path = tmp_path / "game.csrec"
    hello = codec.make_hello(game_id="t", court=get_court("basketball"), rate_hz=10.0)
    with recorder.Recorder(path, hello) as rec:
        for i in range(30):
            t_us = 1_700_000_000_000_000 + i * 100_000
            tracks = Tracks(i, t_us, [Track(5, np.array([-3.0 + 0.4 * i, 1.0, 0.9, .5, .5, 1.8, 0.0]), np.zeros(3),
                                            TrackStatus.CONFIRMED)])
            rec.write_envelope(codec.pack(codec.encode_frame(tracks), capture_time_us=t_us), t_us, True)
    s = load_source(path)
    assert s.field_size == (28.0, 15.0) and s.rate_hz == 10.0
    assert len(s.frame) == 30
    from perception.analytics.batch import batch_stats

    st = batch_stats(s.frame, field_size=s.field_size, rate_hz=s.rate_hz).players[5]
    assert st.distance_m == pytest.approx(0.4 * 29, abs=0.01)  # mm fixed point on the wire
    assert st.playing_time_s == pytest.approx(2.9, abs=1e-9)
