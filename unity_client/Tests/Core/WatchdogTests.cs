// The receive watchdog against a real local WebSocket server that stops sending (StubServer).
using System;
using System.Diagnostics;
using System.Threading;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class WatchdogTests
    {
        [Test]
        public static void HungServerIsDetectedWithinOneSecondAndReconnected()
        {
            using (var server = new StubServer(10f) { HangConnection = 1, HangAfterFrames = 8 })
            {
                var client = new StreamClient(new Uri(server.Url), new StreamClientOptions
                {
                    InitialBackoffMs = 100, StallReconnectMs = 1000, PingIntervalMs = 0,
                });
                client.Start();
                long stalledAtMs = -1, frames = 0, framesAfter = 0;
                bool sawOpen = false;
                var sw = Stopwatch.StartNew();
                try
                {
                    while (sw.ElapsedMilliseconds < 10000)
                    {
                        client.Drain(r => { if (r.Envelope.Payload == PayloadCase.Frame) { frames++; if (server.Connections >= 2) framesAfter++; } });
                        ConnectionState st = client.State;
                        if (st == ConnectionState.Open) sawOpen = true;
                        if (st == ConnectionState.Stalled && stalledAtMs < 0) stalledAtMs = server.Clock.ElapsedMilliseconds;
                        if (framesAfter >= 3) break;
                        Thread.Sleep(5);
                    }
                }
                finally { client.Stop(); }
                Assert.True(sawOpen, "connected");
                Assert.True(frames >= 8, "frames before the hang: " + frames);
                Assert.True(server.HungAtMs >= 0 && stalledAtMs >= 0, "stall detected (hung at " + server.HungAtMs + " ms)");
                long detect = stalledAtMs - server.HungAtMs;
                Console.WriteLine("  hung server detected after " + detect + " ms (last frame to Stalled)");
                Assert.True(detect <= 1000, "detected within 1 s of the last frame: " + detect + " ms");
                Assert.True(detect >= 300, "not before the stall limit (5 frame intervals = 500 ms): " + detect + " ms");
                Assert.Equal(1L, Interlocked.Read(ref client.Stalls), "one stall");
                Assert.Equal(1L, Interlocked.Read(ref client.StallReconnects), "one reconnect forced by the watchdog");
                Assert.True(server.Connections >= 2, "reconnected: " + server.Connections + " connections");
                Assert.True(framesAfter >= 3, "frames flow again after the reconnect: " + framesAfter);
            }
        }

        [Test]
        public static void QuietReplayIsNotAStall()
        {
            var c = new StreamClient(new Uri("ws://127.0.0.1:1/"), new StreamClientOptions { PingIntervalMs = 1000 });
            long frames = c.StallAfterUs;
            c.ExpectFrames = false;   // a paused replay sends no frames, only Pongs
            Assert.Equal(500000L, frames, "5 frame intervals at 10 Hz");
            Assert.Equal(3000000L, c.StallAfterUs, "paused: 3 ping intervals");
            // a decimated subscription (2 Hz) stretches the frame interval: no false stall between its frames
            var d = new StreamClient(new Uri("ws://127.0.0.1:1/"), new StreamClientOptions { Subscribe = new Courtside.Core.Wire.Subscribe { MaxRateHz = 2f } });
            Assert.Equal(500000L, d.FrameIntervalUs(10f), "2 Hz subscription");
            Assert.Equal(100000L, c.FrameIntervalUs(10f), "10 Hz sensor rate");
            Assert.Equal(33333L, c.FrameIntervalUs(30f), "30 Hz sensor rate");
        }
    }
}
