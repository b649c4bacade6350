// The jitter buffer: interpolation, extrapolation over a missing frame, clock offset, ordering.
using System;
using System.Collections.Generic;

namespace Courtside.Core.Tests
{
    public static class JitterBufferTests
    {
        private const long T0 = 1765500000000000L;

        /// <summary>A frame with one player (id 5) at x = x0 + v t on a straight line, joints offset from it.</summary>
        private static PlayerFrame Frame(long frameId, long tUs, float x, float vx, bool joints = true, long lagUs = 30000)
        {
            var f = new PlayerFrame { FrameId = frameId, CaptureUs = tUs, SendUs = tUs + lagUs };
            var s = new PlayerState { Id = 5, Position = new Vec3(x, 0.9f, 2f), Velocity = new Vec3(vx, 0f, 0f), HasVelocity = true };
            if (joints)
            {
                s.Joints = new Vec3[15];
                for (int j = 0; j < 15; j++) s.Joints[j] = s.Position + new Vec3(0.01f * j, 0.05f * j, -0.02f * j);
            }
            f.Players[5] = s;
            return f;
        }

        [Test]
        public static void InterpolatesBetweenTwoFrames()
        {
            var jb = new JitterBuffer();
            jb.Add(Frame(1, T0, 0f, 4f));
            jb.Add(Frame(2, T0 + 100000, 0.4f, 4f));   // constant 4 m/s: the Hermite curve is the straight line
            var o = new Dictionary<int, PlayerState>();
            Assert.Equal(SampleKind.Interpolated, jb.Sample(T0 + 25000, o), "kind");
            Assert.Near(new Vec3(0.1f, 0.9f, 2f), o[5].Position, 1e-5f, "position at 25 %");
            Assert.Near(new Vec3(0.1f + 0.07f, 0.9f + 0.35f, 2f - 0.14f), o[5].Joints[7], 1e-5f, "joint 7 at 25 %");
            Assert.Equal(SampleKind.Exact, jb.Sample(T0 + 100000, o), "on the frame");
            Assert.Near(new Vec3(0.4f, 0.9f, 2f), o[5].Position, 1e-6f, "on frame 2");
        }

        [Test]
        public static void InterpolationUsesVelocities()
        {
            // frames 0.1 s apart at x = 0 and x = 0.3, velocity 0 then 6 m/s (accelerating): the Hermite curve lies
            // below the straight line early on (slow start), and matches the end velocity's direction.
            var jb = new JitterBuffer(new JitterBufferOptions { MaxCurveDeviationM = 0.2f });
            jb.Add(Frame(1, T0, 0f, 0f));
            jb.Add(Frame(2, T0 + 100000, 0.3f, 6f));
            var o = new Dictionary<int, PlayerState>();
            jb.Sample(T0 + 50000, o);
            // x(0.5) = 0.5 x1 + h (u^3 - u^2) v1 = 0.15 - 0.1 * 0.125 * 6 = 0.075
            Assert.Near(0.075, o[5].Position.x, 1e-5, "Hermite midpoint");
            Assert.Near(0.075 + 0.07, o[5].Joints[7].x, 1e-5, "joints move with the curve");
            // the default limit (4 cm) clamps the 7.5 cm bend: 0.15 - 0.04
            var jbc = new JitterBuffer();
            jbc.Add(Frame(1, T0, 0f, 0f));
            jbc.Add(Frame(2, T0 + 100000, 0.3f, 6f));
            jbc.Sample(T0 + 50000, o);
            Assert.Near(0.11, o[5].Position.x, 1e-5, "bend clamped to 4 cm");
            // no velocities: straight line
            var a = Frame(1, T0, 0f, 0f); a.Players[5].HasVelocity = false;
            var b = Frame(2, T0 + 100000, 0.3f, 6f); b.Players[5].HasVelocity = false;
            var jb2 = new JitterBuffer();
            jb2.Add(a); jb2.Add(b);
            jb2.Sample(T0 + 50000, o);
            Assert.Near(0.15, o[5].Position.x, 1e-5, "linear without velocities");
        }

        [Test]
        public static void ExtrapolatesOverOneMissingFrame()
        {
            var jb = new JitterBuffer(new JitterBufferOptions { MaxExtrapolationUs = 150000 });
            jb.Add(Frame(1, T0, 0f, 5f));
            jb.Add(Frame(2, T0 + 100000, 0.5f, 5f));
            // frame 3 (T0 + 200 ms) never arrives; playback at T0 + 180 ms extrapolates from frame 2 at 5 m/s
            var o = new Dictionary<int, PlayerState>();
            Assert.Equal(SampleKind.Extrapolated, jb.Sample(T0 + 180000, o), "kind");
            Assert.Near(new Vec3(0.9f, 0.9f, 2f), o[5].Position, 1e-5f, "x = 0.5 + 5 * 0.08");
            Assert.Near(new Vec3(0.9f + 0.03f, 0.9f + 0.15f, 2f - 0.06f), o[5].Joints[3], 1e-5f, "joints carried along");
            // past the limit the pose is held where extrapolation stopped
            Assert.Equal(SampleKind.Held, jb.Sample(T0 + 400000, o), "held");
            Assert.Near(1.25, o[5].Position.x, 1e-5, "held at 0.5 + 5 * 0.15");
            // frame 4 arrives: playback between 2 and 4 interpolates across the gap
            jb.Add(Frame(4, T0 + 300000, 1.5f, 5f));
            Assert.Equal(SampleKind.Interpolated, jb.Sample(T0 + 200000, o), "across the gap");
            Assert.Near(1.0, o[5].Position.x, 1e-5, "x at 200 ms");
        }

        [Test]
        public static void OutOfOrderAndDuplicateFrames()
        {
            var jb = new JitterBuffer(new JitterBufferOptions { Capacity = 4 });
            Assert.True(jb.Add(Frame(2, T0 + 100000, 0.4f, 4f)), "frame 2");
            Assert.True(jb.Add(Frame(1, T0, 0f, 4f)), "frame 1 late");
            Assert.True(!jb.Add(Frame(1, T0, 0f, 4f)), "duplicate refused");
            Assert.Equal(1L, jb.Duplicates, "duplicates counted");
            Assert.Equal(T0, jb.OldestCaptureUs, "sorted");
            for (int i = 3; i < 8; i++) jb.Add(Frame(i, T0 + (i - 1) * 100000L, 0.4f * (i - 1), 4f));
            Assert.Equal(4, jb.Count, "bounded");
            Assert.Equal(T0 + 300000, jb.OldestCaptureUs, "oldest dropped first");
        }

        [Test]
        public static void PlayersComingAndGoing()
        {
            var jb = new JitterBuffer();
            PlayerFrame a = Frame(1, T0, 0f, 1f), b = Frame(2, T0 + 100000, 0.1f, 1f);
            a.Players[9] = new PlayerState { Id = 9, Position = new Vec3(3, 0.9f, 0), Velocity = new Vec3(0, 0, 2), HasVelocity = true };
            b.Players[8] = new PlayerState { Id = 8, Position = new Vec3(-3, 0.9f, 0) };
            jb.Add(a); jb.Add(b);
            var o = new Dictionary<int, PlayerState>();
            jb.Sample(T0 + 50000, o);
            Assert.True(o.ContainsKey(9), "player leaving is extrapolated");
            Assert.Near(new Vec3(3, 0.9f, 0.1f), o[9].Position, 1e-5f, "leaving player moved 50 ms");
            Assert.True(!o.ContainsKey(8), "a new player appears at its first frame");
            jb.Sample(T0 + 100000, o);
            Assert.True(o.ContainsKey(8), "new player at its frame");
        }

        [Test]
        public static void ClockOffsetFromPingPong()
        {
            var c = new ClockOffset(8);
            // server clock = client + 5 s; one-way delays vary; the shortest round trip wins
            long off = 5000000;
            c.AddRoundTrip(1000000, 1000000 + off + 40000, 1000000 + 60000); // asymmetric: 40 out, 20 back
            c.AddRoundTrip(2000000, 2000000 + off + 3000, 2000000 + 6000);   // 3 ms each way
            c.AddRoundTrip(3000000, 3000000 + off + 90000, 3000000 + 100000);
            Assert.Near(off, c.OffsetUs, 1, "offset from the 6 ms round trip");
            Assert.Equal(6000L, c.BestRoundTripUs, "best rtt");
            // four-timestamp form: the server held the ping 2 ms
            var c4 = new ClockOffset();
            c4.AddRoundTrip(1000, 1000 + off + 3000, 1000 + off + 5000, 1000 + 8000);
            Assert.Near(off, c4.OffsetUs, 1, "NTP offset");
            Assert.Equal(6000L, c4.BestRoundTripUs, "rtt without server hold");
            // one-way only: max(send - recv) is low by the one-way delay
            var c1 = new ClockOffset();
            c1.AddOneWay(10000000 + off, 10000000 + 7000);
            c1.AddOneWay(10100000 + off, 10100000 + 2000);
            Assert.Near(off - 2000, c1.OffsetUs, 1, "one-way bound");
        }

        [Test]
        public static void PlaybackRunsTheDelayBehindOnTheServerClock()
        {
            var opt = new JitterBufferOptions { DelayUs = 150000 };
            var jb = new JitterBuffer(opt);
            long off = -3000000; // server clock 3 s behind the client's
            jb.Clock.AddRoundTrip(50000000, 50000000 + off + 1000, 50000000 + 2000);
            jb.Add(Frame(1, T0, 0f, 1f, true, 30000));
            jb.Add(Frame(2, T0 + 100000, 0.1f, 1f, true, 35000));
            Assert.Equal(30000L, jb.LagUs, "server latency = min(send - capture)");
            long client = T0 + 30000 + 150000 - off; // client time when capture T0 should be on screen
            Assert.Near(T0, jb.PlaybackTimeUs(client), 1, "playback time");
            // a replay seek (send - capture jumps by minutes) clears the buffer
            jb.Add(Frame(3, T0 - 600000000L, 0f, 0f, true, 600030000L));
            Assert.Equal(1, jb.Count, "cleared on discontinuity");
            Assert.Equal(1L, jb.Cleared, "counted");
        }
    }
}
