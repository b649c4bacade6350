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
            var q = new MessageQueue(3);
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
            // only non-frames: nothing is dropped, the queue grows past capacity
            var q2 = new MessageQueue(2);
            for (ulong i = 0; i < 5; i++) q2.Add(Msg(PayloadCase.Stats, i));
            Assert.Equal(5, q2.Count, "stats never dropped");
            Assert.Throws<ArgumentOutOfRangeException>(() => new MessageQueue(0), "capacity 0");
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
