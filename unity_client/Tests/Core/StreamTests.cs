// The bounded message queue and the stream client's reconnect loop (no server needed).
using System;
using System.Threading;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class StreamTests
    {
        private static Received Msg(PayloadCase c, ulong seq)
        {
            return new Received { Envelope = new Envelope { Payload = c, Sequence = seq }, ClientRecvUs = (long)seq };
        }

        [Test]
        public static void QueueDropsOldestFrameOnly()
        {
            long now = 0;
            var q = new MessageQueue(3, () => now);   // a still clock: the consumer never goes stale
            Assert.True(q.Add(Msg(PayloadCase.Hello, 1)), "hello");
            Assert.True(q.Add(Msg(PayloadCase.Frame, 2)), "frame 2");
            Assert.True(q.Add(Msg(PayloadCase.Frame, 3)), "frame 3");
            Assert.True(!q.Add(Msg(PayloadCase.Event, 4)), "full: a frame is dropped");
            Assert.Equal(1L, q.Dropped, "dropped");
            Received r;
            Assert.True(q.TryTake(out r) && r.Envelope.Sequence == 1, "hello kept, first");
            Assert.True(q.TryTake(out r) && r.Envelope.Sequence == 3, "frame 2 (the oldest frame) was dropped");
            Assert.True(q.TryTake(out r) && r.Envelope.Sequence == 4, "event kept");
            Assert.True(!q.TryTake(out r), "empty");
            // only stats: the older ones are coalesced, the newest kept; Hello and Errors are never dropped
            var q2 = new MessageQueue(2, () => now);
            for (ulong i = 0; i < 5; i++) q2.Add(Msg(PayloadCase.Stats, i));
            Assert.Equal(2, q2.Count, "stats bounded");
            Assert.Equal(3L, q2.Coalesced, "older stats coalesced");
            for (ulong i = 0; i < 4; i++) q2.Add(Msg(PayloadCase.Error, 10 + i));
            Assert.Equal(5, q2.Count, "errors kept past capacity (one stats left)");
            Assert.True(q2.TryTake(out r) && r.Envelope.Sequence == 4, "the newest stats kept");
            Assert.Throws<ArgumentOutOfRangeException>(() => new MessageQueue(0), "capacity 0");
        }

        [Test]
        public static void PausedQueueHoldsOneFrameAndCoalescesStats()
        {
            long now = 0;
            var recycled = new System.Collections.Generic.List<Envelope>();
            var q = new MessageQueue(64, () => now) { Recycle = recycled.Add };
            q.Paused = true;
            q.Add(Msg(PayloadCase.Hello, 1));
            for (ulong i = 0; i < 300; i++)
            {
                q.Add(Msg(PayloadCase.Frame, 100 + i));
                if (i % 10 == 0) q.Add(Msg(PayloadCase.Stats, 1000 + i));
                if (i % 10 == 5) q.Add(Msg(PayloadCase.Pong, 2000 + i));
            }
            Assert.Equal(1, q.PendingFrames, "at most one pending frame while paused");
            Assert.Equal(4, q.Count, "hello, one frame, one stats, one pong");
            Assert.Equal(299L, q.Dropped, "superseded frames counted");
            Assert.Equal(299, recycled.Count, "superseded frames handed back for reuse");
            Received r;
            Assert.True(q.TryTake(out r) && r.Envelope.Payload == PayloadCase.Hello, "hello kept");
            ulong frame = 0, stats = 0;
            while (q.TryTake(out r))
            {
                if (r.Envelope.Payload == PayloadCase.Frame) frame = r.Envelope.Sequence;
                if (r.Envelope.Payload == PayloadCase.Stats) stats = r.Envelope.Sequence;
            }
            Assert.Equal(399UL, frame, "the newest frame is the one kept");
            Assert.Equal(1290UL, stats, "the newest stats is the one kept");
        }

        [Test]
        public static void AConsumerThatStopsTakingCountsAsPaused()
        {
            long now = 0;
            var q = new MessageQueue(64, () => now);
            q.Add(Msg(PayloadCase.Frame, 1));
            q.Add(Msg(PayloadCase.Frame, 2));
            Assert.Equal(2, q.PendingFrames, "running: frames queue up");
            now += q.StaleAfterUs + 1;   // the app stopped calling Drain (backgrounded without a pause callback)
            for (ulong i = 3; i < 50; i++) q.Add(Msg(PayloadCase.Frame, i));
            Assert.Equal(1, q.PendingFrames, "stale consumer: one frame pending");
            Received r;
            q.TryTake(out r);
            Assert.Equal(49UL, r.Envelope.Sequence, "the newest");
            q.Add(Msg(PayloadCase.Frame, 50));
            q.Add(Msg(PayloadCase.Frame, 51));
            Assert.Equal(2, q.PendingFrames, "taking again: running");
        }

        [Test]
        public static void ReconnectsWithBackoffWhenRefused()
        {
            // a port with nothing listening: every attempt fails fast; the client keeps retrying, doubling its wait
            var l = new System.Net.Sockets.TcpListener(System.Net.IPAddress.Loopback, 0);
            l.Start();
            int port = ((System.Net.IPEndPoint)l.LocalEndpoint).Port;
            l.Stop();
            var c = new StreamClient(new Uri("ws://127.0.0.1:" + port + "/"),
                new StreamClientOptions { InitialBackoffMs = 50, MaxBackoffMs = 200, ConnectTimeoutMs = 1000 });
            c.Start();
            var sw = System.Diagnostics.Stopwatch.StartNew();
            while (Interlocked.Read(ref c.Attempts) < 3 && sw.ElapsedMilliseconds < 15000) Thread.Sleep(20);
            ConnectionState s = c.State;
            string err = c.LastError;
            long attempts = Interlocked.Read(ref c.Attempts);
            c.Stop();
            Assert.True(attempts >= 3, "kept retrying: " + attempts + " attempts in " + sw.ElapsedMilliseconds + " ms");
            Assert.True(s == ConnectionState.Waiting || s == ConnectionState.Connecting, "retrying: " + s);
            Assert.True(err != null, "the connection error is kept");
            Assert.Equal(ConnectionState.Stopped, c.State, "stopped");
            Assert.Equal(0L, c.Connections, "never connected");
            Assert.Throws<ArgumentException>(() => new StreamClient(new Uri("http://127.0.0.1/")), "http:// refused");
        }

        [Test]
        public static void ResetTimingKeepsFrames()
        {
            var jb = new JitterBuffer();
            var f = new PlayerFrame { FrameId = 1, CaptureUs = 1000000, SendUs = 1030000 };
            f.Players[1] = new PlayerState { Id = 1 };
            jb.Add(f);
            Assert.Equal(30000L, jb.LagUs, "lag");
            jb.ResetTiming();
            Assert.Equal(0L, jb.LagUs, "lag forgotten");
            Assert.Equal(1, jb.Count, "frames kept");
            var g = new PlayerFrame { FrameId = 2, CaptureUs = 1100000, SendUs = 1900000 };
            jb.Add(g);
            Assert.Equal(800000L, jb.LagUs, "re-learnt after a pause");
            Assert.Equal(2, jb.Count, "no clear: the lag was re-learnt, not a jump");
        }
    }
}
