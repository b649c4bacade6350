"""The paper's real frame (no ground truth) streams through the perception loop."""

from __future__ import annotations

import asyncio

from perception.pipeline import PipelineOptions
from server.client import StreamClient
from server.local import LocalStream
from server.source import DatasetPerceptionSource, make_source


def test_dataset_without_ground_truth_goes_through_perception(basketball_sample):
    src = make_source(str(basketball_sample), loop=False)
    assert isinstance(src, DatasetPerceptionSource)


def test_real_sample_streams_detected_players(basketball_sample):
    src = DatasetPerceptionSource(basketball_sample, loop=True,
                                  pipeline_options=PipelineOptions(pose="triangulation"))

    async def main():
        async with LocalStream(src, keep=True) as s:
            await s.wait_frames(1, timeout=60)
            async with StreamClient(s.url) as c:
                assert c.state.hello.court.name == "basketball"
                for _ in range(30):
                    env = await c.next_frame(timeout=60)
                    if len(env.frame.players) >= 5:
                        return env
            return None

    env = asyncio.run(main())
    # the real frame, looped, shows the people the geometric detector finds on the court (about ten)
    assert env is not None, "no frame with detected players arrived"
    assert 5 <= len(env.frame.players) <= 16
