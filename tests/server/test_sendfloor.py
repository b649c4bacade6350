"""The send-floor diagnostic of ``courtside bench stream --floor``."""

from server.sendfloor import send_floor


def test_send_floor_times_every_socket():
    r = send_floor(20, size=600, rounds=3, rate_hz=50)
    assert r["clients"] == 20 and r["bytes"] == 600 and r["rounds"] == 3
    assert 0 < r["loop_ms_p50"] <= r["loop_ms_p99"]
    assert r["us_per_send_p50"] > 0 and r["cpu_us_per_send_p50"] > 0
    assert r["compiled_cpu_us_per_send_p50"] is None or r["compiled_cpu_us_per_send_p50"] > 0
