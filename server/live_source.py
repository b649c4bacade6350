"""``--source live:RIG.yaml``: live Livox units and camera streams -> the perception loop -> the stream.

The rig file's ``live:`` section (``perception.live.rigconfig``) names each unit's serial and each
camera's URL. ``LiveRigSource`` starts the live rig (``perception.live.source.LiveRig``), runs every
assembled 100 ms window through ``perception.pipeline.Pipeline`` and yields its tracks and poses. The
live rig paces itself (windows are released by the clock), so the runner publishes each state as it
comes (when perception is slower than the sensors, the windows it could not take are skipped and counted in
``courtside_live_windows_skipped_behind_total``, so the stream never falls further behind), with the window's start (Unix µs on the rig clock) as capture time: a client's ``now - capture``
is the sensor-to-viewer latency. Per-sensor health goes to ``/metrics`` as ``courtside_live_*`` gauges
once ``attach_metrics`` was given the server's metrics.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator

from perception.errors import CourtsideError, DataSourceError
from perception.geometry.courts import get_court
from server.source import GameInfo, LiveSource, LiveState, ProfileChanges, perceived_states

__all__ = ["LiveRigSource"]

log = logging.getLogger(__name__)


class LiveRigSource(LiveSource):
    """Live sensors through perception.

    Args:
        rig_path: a rig file with a ``live`` section.
        game_id: announced in Hello (default "live").
        pipeline_options, config: the perception loop's options and config (None = defaults).
    Raises:
        ConfigError: the live section is bad; CalibrationError: the rig part is (both name file and field).
        DataSourceError: the pipeline cannot be built.
    """

    realtime = False

    def __init__(self, rig_path: str, game_id: str | None = None, pipeline_options=None, config=None):
        from perception.live.rigconfig import read_live_rig
        from perception.live.source import LiveRig

        rig, live = read_live_rig(rig_path)  # ConfigError / CalibrationError name the file and field
        try:
            from perception.pipeline import Pipeline

            self.pipeline = Pipeline(rig, get_court(rig.court), config=config, options=pipeline_options)
        except (ImportError, CourtsideError) as exc:
            raise DataSourceError("perception", f"cannot build the pipeline: {exc}") from exc
        self.live = LiveRig(rig, live)
        self.errors = 0
        self.metrics = None
        self._profiles = ProfileChanges()
        self.info = GameInfo(game_id=game_id or "live", court=get_court(rig.court), rig=rig,
                             rate_hz=float(rig.rate_hz),
                             description=f"live sensors ({len(live.units)} Livox units, {len(live.cameras)} "
                             "cameras) -> perception (detection, tracking, pose, stats)")

    def attach_metrics(self, metrics) -> None:
        """Publish the live sensors' health into the server's ``Metrics`` after every window."""
        self.metrics = metrics

    def _publish_health(self) -> None:
        if self.metrics is None:
            return
        for name, labels, value in self.live.health():
            self.metrics.set(name, float(value), **labels)

    def states(self) -> Iterator[LiveState]:
        yield from perceived_states(self, self._windows())

    def _windows(self):
        for frame in self.live.frames(latest_only=True):  # a slow perception step skips windows, never lags
            self._publish_health()
            yield frame

    def close(self) -> None:
        self.live.stop()
