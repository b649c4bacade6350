"""Sensor-to-viewer latency of a running stream: ``python scripts/live_latency.py ws://HOST:PORT/ SECONDS``.

Reads Frame envelopes for SECONDS and prints the p50 / p99 / max of ``now - capture_time_us`` (ms) as JSON;
with ``serve --source live:RIG.yaml`` the capture time is the window's start on the rig clock.
"""

import asyncio
import json
import sys
import time

import numpy as np

from server.client import StreamClient


async def main(url, seconds):
    lat = []
    async with StreamClient(url, open_timeout=30) as c:
        end = time.time() + seconds
        while time.time() < end:
            env = await c.next_frame(timeout=30)
            lat.append(time.time_ns() // 1000 - env.capture_time_us)
    lat = np.array(lat) / 1000.0
    print(json.dumps({"frames": len(lat), "latency_ms_p50": round(float(np.percentile(lat, 50)), 1),
                      "latency_ms_p99": round(float(np.percentile(lat, 99)), 1), "latency_ms_max": round(float(lat.max()), 1)}))

if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], float(sys.argv[2])))
