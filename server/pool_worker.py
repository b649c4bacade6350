"""One fan-out worker process of ``server.pool``: a StreamServer + Hub fed over a Unix socket.

Run by ``WorkerPool`` as ``python -m server.pool_worker FD INDEX`` (FD: its end of the socket pair). It
listens on the configured host and port with ``SO_REUSEPORT``, publishes every ``("item", ...)`` message
into its hub, forwards its viewers' replay commands to the main process and reports its counts once a
second. It ends when the main process says stop or its socket closes.
"""

from __future__ import annotations

import asyncio
import logging
import signal
import socket
import sys

from proto import courtside_pb2 as pb
from server.app import StreamServer
from server.hub import Hub
from server.metrics import Metrics
from server.pool import frame_message, read_message, unpack_item

__all__ = ["RemoteControl", "main"]

log = logging.getLogger(__name__)


class RemoteControl:
    """The runner as a worker's StreamServer sees it: commands go to the main process."""

    def __init__(self, writer: asyncio.StreamWriter, exit_at_end: bool):
        self.writer, self.exit_at_end = writer, exit_at_end

    def command(self, name: str, **kwargs) -> None:
        self.writer.write(frame_message(("cmd", name, kwargs)))


def _report(hub: Hub) -> dict:
    m = hub.metrics
    fan = m.histograms.get("fanout")
    bad = sum(v for k, v in m.counters.items() if k.startswith("bad_client_messages_total"))
    return {"clients": len(hub.clients), "messages_sent_total": m.counter("messages_sent_total"),
            "frames_dropped_total": m.counter("frames_dropped_total"), "bad_client_messages_total": bad,
            "frames_total": hub.frames_published, "fanout_s": fan.total if fan else 0.0, "fanout_n": fan.n if fan else 0}


def _server(config: dict, hub: Hub, writer: asyncio.StreamWriter, health: dict) -> StreamServer:
    opts = dict(config["options"])
    cert, key = opts.pop("tls_cert", None), opts.pop("tls_key", None)
    if cert:
        from server.tls import server_context

        opts["ssl_context"] = server_context(cert, key)
    control = RemoteControl(writer, config["exit_at_end"]) if config["control"] else None
    return StreamServer(hub, config["host"], config["port"], control=control, reuse_port=True,
                        health=lambda: health["ok"], health_info=lambda: dict(health["info"] or {}), **opts)


async def _reports(hub: Hub, writer: asyncio.StreamWriter) -> None:
    while True:
        writer.write(frame_message(("report", _report(hub))))
        await asyncio.sleep(1.0)


async def serve(fd: int) -> int:
    """The worker's loop (returns its exit status)."""
    reader, writer = await asyncio.open_connection(sock=socket.socket(fileno=fd))
    msg = await read_message(reader)
    if not msg or msg[0] != "config":
        print("courtside: stream worker: no configuration from the main process", file=sys.stderr)
        return 2
    config = msg[1]
    config["info"].hello = pb.Hello.FromString(config["hello"])
    hub = Hub(config["info"], Metrics(), max_buffer=config["options"].pop("max_buffer", 64 * 1024))
    health = {"ok": True, "info": None}
    server = _server(config, hub, writer, health)
    await server.start()
    writer.write(frame_message(("ready", server.port)))
    reports = asyncio.get_running_loop().create_task(_reports(hub, writer))
    try:
        while True:
            msg = await read_message(reader)
            if msg is None or msg[0] == "stop":
                break
            if msg[0] == "item":
                hub.publish(unpack_item(msg))
            elif msg[0] == "health":
                health["ok"], health["info"] = msg[1], msg[2]
    finally:
        reports.cancel()
        await server.stop()
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m server.pool_worker FD INDEX (started by courtside serve --stream-workers)",
              file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process handles ^C and stops the workers
    logging.basicConfig(level=logging.WARNING, format=f"courtside: stream worker {argv[1]}: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    return asyncio.run(serve(int(argv[0])))


if __name__ == "__main__":
    sys.exit(main())
