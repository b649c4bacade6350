// Forward compatibility and damage control: unknown payloads and fields are skipped and counted (not malformed),
// a bad player is dropped from its frame, decode reuse gives the same result as a fresh decode.
using System;
using System.Collections.Generic;
using System.IO;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class ForwardCompatTests
    {
        private static byte[] Golden(string name) { return File.ReadAllBytes(Path.Combine(TestRunner.GoldenDir, name + ".bin")); }

        [Test]
        public static void UnknownPayloadTypeIsSkippedAndCountedNotMalformed()
        {
            // schema_version 9, sequence 5, and payload field 40 (a message type from a newer server)
            byte[] b = { 0x08, 0x09, 0x10, 0x05, 0xc2, 0x02, 0x02, 0x08, 0x01 };
            var c = new DecodeCounters();
            Envelope e = Codec.DecodeEnvelope(b, 0, b.Length, c);
            Assert.Equal(PayloadCase.Unknown, e.Payload, "unknown payload");
            Assert.Equal(1L, c.UnknownPayloads, "counted as an unknown payload");
            Assert.Equal(1L, c.UnknownFields, "and as an unknown field");
            Assert.Equal(5UL, e.Sequence, "the header is still read");
            // an envelope with nothing at all is still malformed
            Assert.Throws<WireFormatException>(() => Codec.DecodeEnvelope(new byte[] { 0x08, 0x09 }, 0, 2, c), "no payload");
        }

        [Test]
        public static void UnknownFieldsInsideMessagesAreCounted()
        {
            // a Frame whose one player carries field 15 (varint) and field 16 (bytes) from a newer schema
            var w = new WireWriter();
            w.UInt32(1, 4);
            w.PackedSInt32(3, new[] { 1, 2, 3 });
            w.UInt32(15, 7);
            w.Bytes(16, new byte[] { 1, 2 });
            var f = new WireWriter();
            f.UInt64(1, 9);
            f.Message(2, w);
            f.UInt32(5, 1);
            var env = new WireWriter();
            env.Message(12, f);
            byte[] b = env.ToArray();
            var c = new DecodeCounters();
            Envelope e = Codec.DecodeEnvelope(b, 0, b.Length, c);
            Assert.Equal(1, e.Frame.Players.Count, "the player is kept");
            Assert.Equal(4u, e.Frame.Players[0].PlayerId, "its known fields are read");
            Assert.Equal(3L, c.UnknownFields, "three unknown fields skipped");
            Assert.Equal(0L, c.UnknownPayloads, "the payload is known");
        }

        [Test]
        public static void OneBadPlayerIsDroppedNotTheFrame()
        {
            Envelope good = Codec.DecodeEnvelope(Golden("frame"));
            int n = good.Frame.Players.Count;
            // rebuild the golden frame with a bad player (45 joints expected, 44 sent) in the middle
            var f = new WireWriter();
            f.UInt64(1, good.Frame.FrameId);
            for (int i = 0; i < n; i++)
            {
                WirePlayer p = good.Frame.Players[i];
                var w = new WireWriter();
                w.UInt32(1, p.PlayerId);
                w.Int32(2, (int)p.Status);
                w.PackedSInt32(3, p.PositionMm);
                if (i == 1)
                {
                    var bad = new List<int>(p.JointsMm.Count > 0 ? p.JointsMm : new List<int>(new int[45]));
                    bad.RemoveAt(0);
                    w.PackedSInt32(7, bad);
                }
                else w.PackedSInt32(7, p.JointsMm);
                f.Message(2, w);
            }
            var env = new WireWriter();
            env.Int64(3, 123);
            env.Message(12, f);
            byte[] b = env.ToArray();
            var c = new DecodeCounters();
            Envelope e = Codec.DecodeEnvelope(b, 0, b.Length, c);
            Assert.Equal(n - 1, e.Frame.Players.Count, "the other players stay");
            Assert.Equal(1, e.Frame.DroppedPlayers, "the frame says one was dropped");
            Assert.Equal(1L, c.DroppedPlayers, "counted");
            Assert.True(c.LastDropped.StartsWith("envelope.frame.players[1].joints_mm", StringComparison.Ordinal), c.LastDropped);
            Assert.Equal(good.Frame.Players[2].PlayerId, e.Frame.Players[1].PlayerId, "order of the rest kept");
            // a length running past the frame is the whole message's damage: malformed
            byte[] cut = new byte[b.Length - 3];
            Array.Copy(b, cut, cut.Length);
            Assert.Throws<WireFormatException>(() => Codec.DecodeEnvelope(cut), "truncated frame");
        }

        [Test]
        public static void DecodeIntoAReusedEnvelopeEqualsAFreshDecode()
        {
            Envelope reuse = null;
            foreach (string name in new[] { "frame", "hello", "frame_empty", "frame", "stats", "frame", "snapshot", "frame" })
            {
                byte[] b = Golden(name);
                reuse = Codec.DecodeEnvelope(b, 0, b.Length, null, reuse);
                Envelope fresh = Codec.DecodeEnvelope(b);
                Assert.Equal(string.Join("|", WireTests.Describe(fresh, "")), string.Join("|", WireTests.Describe(reuse, "")),
                             name + " decoded into a reused envelope");
            }
        }

        [Test]
        public static void PoseHoldKeepsTheLastGoodPoseFaded()
        {
            var hold = new PoseHold();
            var s = new PlayerState { Position = new Vec3(1f, 0f, 2f) };
            Vec3[] j = s.PoseBuffer(15);
            for (int i = 0; i < 15; i++) j[i] = new Vec3(1f, 0.1f * i, 2f);
            Assert.Equal(1f, hold.Apply(s, 0.1f), "estimated: opaque");
            // not estimated, the player moved 1 m: the last pose moves with them, faded
            var n = new PlayerState { Position = new Vec3(2f, 0f, 2f), PoseState = PoseState.NotEstimated };
            float a = hold.Apply(n, 0.1f);
            Assert.Near(hold.FadedAlpha, a, 1e-6, "not estimated: faded");
            Assert.True(n.Joints != null, "the last good pose is kept");
            Assert.Near(new Vec3(2f, 1.4f, 2f), n.Joints[14], 1e-5f, "moved with the player");
            // implausible joints: shown faded, not remembered
            var imp = new PlayerState { Position = new Vec3(2f, 0f, 2f), PoseState = PoseState.Implausible };
            Vec3[] ij = imp.PoseBuffer(15);
            for (int i = 0; i < 15; i++) ij[i] = new Vec3(9f, 9f, 9f);
            Assert.Near(hold.FadedAlpha, hold.Apply(imp, 0.1f), 1e-6, "implausible: faded");
            var n2 = new PlayerState { Position = new Vec3(2f, 0f, 2f), PoseState = PoseState.NotEstimated };
            hold.Apply(n2, 0.1f);
            Assert.Near(new Vec3(2f, 1.4f, 2f), n2.Joints[14], 1e-5f, "the implausible pose was not remembered");
            // no pose at all in a v2 stream (unspecified, no joints): none shown; a hold ends after HoldSeconds
            Assert.Equal(0f, hold.Apply(new PlayerState(), 0.1f), "unspecified without joints: no pose");
            var late = new PlayerState { PoseState = PoseState.NotEstimated };
            Assert.Equal(0f, hold.Apply(late, hold.HoldSeconds + 1f), "held too long: no pose");
            Assert.True(late.Joints == null, "never an invented pose");
        }
    }
}
