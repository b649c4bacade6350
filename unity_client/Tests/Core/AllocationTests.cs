// Garbage per render frame in steady state: decode, convert, buffer, sample, hold and retarget 22 players.
using System;
using System.Collections.Generic;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class AllocationTests
    {
        public const int Players = 22;
        public const long BoundBytes = 256;

        /// <summary>The viewer loop of CourtsideConnection + AvatarManager in Core terms, at 90 Hz render and 10 Hz
        /// server frames (decode on the same thread, so its garbage counts too).</summary>
        public sealed class Loop
        {
            public readonly JitterBuffer Buffer = new JitterBuffer();
            public readonly DecodeCounters Counters = new DecodeCounters();
            public readonly Dictionary<int, PlayerState> Output = new Dictionary<int, PlayerState>(64);
            private readonly Dictionary<int, Retargeter> _retargeters = new Dictionary<int, Retargeter>();
            private readonly Dictionary<int, Quat[]> _rotations = new Dictionary<int, Quat[]>();
            private readonly Dictionary<int, PoseHold> _holds = new Dictionary<int, PoseHold>();
            private readonly List<byte[]> _frames = new List<byte[]>();
            private Envelope _envelope;
            private int _next;
            public SampleKind LastKind;
            public int Renders, Interpolated;
            public int Posed, Faded;

            public Loop(int seconds)
            {
                for (int k = 0; k < seconds * 10; k++) _frames.Add(TestStreams.Frame(k, Players));
                for (int p = 1; p <= Players; p++)
                {
                    _retargeters[p] = new Retargeter(RetargetTests.TPose(), RetargetTests.BindRotations(p), new[] { 1.5f, 0.5f });
                    _rotations[p] = new Quat[Retargeter.BoneCount];
                    _holds[p] = new PoseHold();
                }
            }

            /// <summary>One render frame at client time <paramref name="nowUs"/> (server clock = client clock).</summary>
            public void Render(long nowUs, float dtS)
            {
                while (_next < _frames.Count && TestStreams.T0 + _next * 100000L + 30000 <= nowUs)
                {
                    byte[] b = _frames[_next++];
                    _envelope = Codec.DecodeEnvelope(b, 0, b.Length, Counters, _envelope);
                    PlayerFrame f = StreamConvert.ToPlayerFrame(_envelope.Frame, _envelope.CaptureTimeUs, _envelope.SendTimeUs,
                                                                1000, Buffer.RentFrame());
                    Buffer.Add(f, nowUs);
                }
                long play = Buffer.PlaybackTimeUs(nowUs);
                LastKind = Buffer.Sample(play, Output);
                Renders++;
                if (LastKind == SampleKind.Interpolated || LastKind == SampleKind.Exact) Interpolated++;
                Buffer.Trim(play - 1000000);
                Posed = 0; Faded = 0;
                foreach (KeyValuePair<int, PlayerState> kv in Output)
                {
                    float alpha = _holds[kv.Key].Apply(kv.Value, dtS);
                    if (alpha < 1f && alpha > 0f) Faded++;
                    if (kv.Value.Joints != null && _retargeters[kv.Key].Solve(kv.Value.Joints, _rotations[kv.Key], dtS)) Posed++;
                }
            }
        }

        [Test]
        public static void TheMeterSeesAllocations()
        {
            long a = GC.GetAllocatedBytesForCurrentThread();
            var x = new byte[1000];
            long b = GC.GetAllocatedBytesForCurrentThread();
            GC.KeepAlive(x);
            Assert.True(b - a >= 1000, "GC.GetAllocatedBytesForCurrentThread counts a 1000-byte array: " + (b - a));
        }

        /// <summary>Bytes allocated per render frame (max and mean) after a warm-up, at 22 players.</summary>
        public static void Measure(int seconds, out long max, out double mean, out Loop loop)
        {
            loop = new Loop(seconds + 1);
            const long step = 1000000 / 90;
            long t = TestStreams.T0 + 250000;
            int warm = 4 * 90, frames = seconds * 90;
            for (int i = 0; i < warm; i++, t += step) loop.Render(t, step * 1e-6f);
            max = 0;
            long total = 0;
            for (int i = 0; i < frames - warm; i++, t += step)
            {
                long a = GC.GetAllocatedBytesForCurrentThread();
                loop.Render(t, step * 1e-6f);
                long d = GC.GetAllocatedBytesForCurrentThread() - a;
                total += d;
                if (d > max) max = d;
            }
            mean = (double)total / (frames - warm);
        }

        [Test]
        public static void SteadyStateRenderFrameAllocatesAtMost256Bytes()
        {
            long max;
            double mean;
            Loop loop;
            Measure(10, out max, out mean, out loop);
            Assert.Equal(Players, loop.Output.Count, "every player sampled");
            Assert.True(loop.Interpolated >= 0.9 * loop.Renders, "playback between two frames (or on one): " + loop.Interpolated + " of " + loop.Renders);
            Assert.True(loop.Posed >= Players - 1, "players retargeted: " + loop.Posed);
            Assert.True(loop.Faded >= 1, "the implausible player is faded");
            Assert.Equal(0L, loop.Counters.DroppedPlayers, "no player dropped");
            Console.WriteLine("  allocation per render frame at " + Players + " players: max " + max + " B, mean " + mean.ToString("F1") + " B");
            Assert.True(max <= BoundBytes, "bytes allocated in one render frame: " + max + " (bound " + BoundBytes + ")");
        }
    }
}
