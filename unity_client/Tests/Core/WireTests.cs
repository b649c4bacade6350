// Decoding of every golden message written by the Python encoder (unity_client/Tests/make_golden.py).
using System;
using System.Collections;
using System.Collections.Generic;
using System.Globalization;
using System.IO;
using System.Linq;
using System.Reflection;
using System.Text;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class WireTests
    {
        /// <summary>The path=value leaf lines of a decoded object, as make_golden.py's describe().</summary>
        public static List<string> Describe(object o, string path)
        {
            var lines = new List<string>();
            foreach (FieldInfo f in o.GetType().GetFields(BindingFlags.Public | BindingFlags.Instance))
            {
                if (f.FieldType == typeof(PayloadCase)) continue;
                object v = f.GetValue(o);
                if (v == null) continue;
                string name = path + f.Name;
                if (v is byte[])
                {
                    var b = (byte[])v;
                    if (b.Length > 0) lines.Add(name + "=" + string.Concat(b.Select(x => x.ToString("x2"))));
                }
                else if (v is IDictionary)
                {
                    var d = (IDictionary)v;
                    foreach (object k in d.Keys) lines.Add(name + "[" + k + "]=" + Scalar(d[k]));
                }
                else if (v is IList)
                {
                    var l = (IList)v;
                    if (l.Count == 0) continue;
                    Type et = f.FieldType.GetGenericArguments()[0];
                    if (et.IsPrimitive || et == typeof(string))
                    {
                        var parts = new List<string>();
                        foreach (object e in l) parts.Add(Scalar(e));
                        lines.Add(name + "=" + string.Join(",", parts));
                    }
                    else
                    {
                        for (int i = 0; i < l.Count; i++) lines.AddRange(Describe(l[i], name + "[" + i + "]."));
                    }
                }
                else if (f.FieldType.IsClass && f.FieldType != typeof(string))
                {
                    lines.AddRange(Describe(v, name + "."));
                }
                else if (!IsDefault(v))
                {
                    lines.Add(name + "=" + Scalar(v));
                }
            }
            lines.Sort(StringComparer.Ordinal);
            return lines;
        }

        private static bool IsDefault(object v)
        {
            if (v is string) return ((string)v).Length == 0;
            if (v is bool) return !(bool)v;
            if (v is float) return (float)v == 0f;
            if (v.GetType().IsEnum) return Convert.ToInt64(v) == 0;
            return Convert.ToDecimal(v) == 0m;
        }

        private static string Scalar(object v)
        {
            if (v is float) return BitConverter.ToUInt32(BitConverter.GetBytes((float)v), 0).ToString("x8");
            if (v is bool) return (bool)v ? "true" : "false";
            if (v is string) return (string)v;
            if (v.GetType().IsEnum) return Convert.ToInt64(v).ToString(CultureInfo.InvariantCulture);
            return Convert.ToString(v, CultureInfo.InvariantCulture);
        }

        private static Envelope Load(string name)
        {
            return Codec.DecodeEnvelope(File.ReadAllBytes(Path.Combine(TestRunner.GoldenDir, name + ".bin")));
        }

        private static void CheckGolden(string name, PayloadCase expected)
        {
            Envelope e = Load(name);
            Assert.Equal(expected, e.Payload, name + " payload");
            List<string> want = File.ReadAllLines(Path.Combine(TestRunner.GoldenDir, name + ".txt"), Encoding.UTF8)
                .Where(l => l.Length > 0).OrderBy(l => l, StringComparer.Ordinal).ToList();
            List<string> got = Describe(e, "");
            var missing = want.Except(got).ToList();
            var extra = got.Except(want).ToList();
            if (missing.Count > 0 || extra.Count > 0)
                throw new AssertionException(name + ": " + missing.Count + " lines differ; first expected: "
                    + missing.FirstOrDefault() + "; first decoded: " + extra.FirstOrDefault());
            Assert.True(want.Count >= 3, name + ": golden description has lines");
        }

        [Test] public static void Hello() { CheckGolden("hello", PayloadCase.Hello); }
        [Test] public static void Snapshot() { CheckGolden("snapshot", PayloadCase.Snapshot); }
        [Test] public static void Frame() { CheckGolden("frame", PayloadCase.Frame); }
        [Test] public static void FrameEmpty() { CheckGolden("frame_empty", PayloadCase.Frame); }
        [Test] public static void Stats() { CheckGolden("stats", PayloadCase.Stats); }
        [Test] public static void Event() { CheckGolden("event", PayloadCase.Event); }
        [Test] public static void Error() { CheckGolden("error", PayloadCase.Error); }
        [Test] public static void Pong() { CheckGolden("pong", PayloadCase.Pong); }
        [Test] public static void Roster() { CheckGolden("roster", PayloadCase.Roster); }
        [Test] public static void Subscribe() { CheckGolden("subscribe", PayloadCase.Subscribe); }
        [Test] public static void Ping() { CheckGolden("ping", PayloadCase.Ping); }
        [Test] public static void Seek() { CheckGolden("seek", PayloadCase.Seek); }

        [Test]
        public static void EveryGoldenFileIsCovered()
        {
            var names = Directory.GetFiles(TestRunner.GoldenDir, "*.bin").Select(Path.GetFileNameWithoutExtension).ToList();
            var covered = new[] { "hello", "snapshot", "frame", "frame_empty", "stats", "event", "error", "pong", "roster", "subscribe", "ping", "seek" };
            var uncovered = names.Except(covered).ToList();
            Assert.True(uncovered.Count == 0, "golden files without a test: " + string.Join(", ", uncovered));
            // every Envelope payload case has a golden file
            foreach (PayloadCase c in Enum.GetValues(typeof(PayloadCase)))
                if (c != PayloadCase.None && c != PayloadCase.Unknown)
                    Assert.True(names.Contains(c.ToString().ToLowerInvariant()), "no golden file for payload " + c);
        }

        [Test]
        public static void FrameToUnityMatchesPythonDecoder()
        {
            Envelope e = Load("frame");
            PlayerFrame f = StreamConvert.ToPlayerFrame(e.Frame, e.CaptureTimeUs, e.SendTimeUs);
            Assert.Equal(3, f.Players.Count, "players (the Left one dropped)");
            Assert.True(!f.Players.ContainsKey(12), "the Left track is dropped");
            Assert.True(f.Players[11].Joints == null, "tentative track without a pose");
            int n = 0;
            foreach (string line in File.ReadAllLines(Path.Combine(TestRunner.GoldenDir, "frame_unity.txt")))
            {
                if (line.Length == 0) continue;
                string[] p = line.Split(' ');
                int id = int.Parse(p[0]), j = int.Parse(p[1]);
                var want = new Vec3(float.Parse(p[2], CultureInfo.InvariantCulture), float.Parse(p[3], CultureInfo.InvariantCulture),
                                    float.Parse(p[4], CultureInfo.InvariantCulture));
                Assert.Near(want, f.Players[id].Joints[j], 1e-5f, "player " + id + " joint " + j);
                n++;
            }
            Assert.Equal(30, n, "joints compared");
            Assert.Near(1.0, f.Players[3].Confidence[4], 1e-6, "confidence absent = 1");
            Assert.Near(0xe1 / 255.0, f.Players[7].Confidence[0], 1e-6, "confidence byte");
            Assert.True(f.Players[3].HasVelocity, "velocity decoded");
            Assert.Near(-6.938, f.Players[3].Velocity.z, 1e-5, "velocity court y -> unity z");
        }

        [Test]
        public static void HelloSkeletonIsBody15()
        {
            Envelope e = Load("hello");
            Assert.True(Courtside.Core.Skeleton.Mismatch(e.Hello.Skeleton.JointNames) == null, "server skeleton = ours");
            Assert.Equal(28f, e.Hello.Court.LengthM, "court length");
            Assert.Equal(1000u, e.Hello.PositionUnitUm, "mm");
            var names = new List<string>(e.Hello.Skeleton.JointNames);
            names[3] = "r_shoulder";
            Assert.True(Courtside.Core.Skeleton.Mismatch(names) != null, "a swapped joint is reported");
            Assert.True(Courtside.Core.Skeleton.Mismatch(names.GetRange(0, 14)) != null, "14 joints reported");
            // bones as perception.skeleton.BONES
            for (int b = 0; b < Courtside.Core.Skeleton.Bones.GetLength(0); b++)
            {
                Assert.Equal((uint)Courtside.Core.Skeleton.Bones[b, 0], e.Hello.Skeleton.Bones[2 * b], "bone " + b + " parent");
                Assert.Equal((uint)Courtside.Core.Skeleton.Bones[b, 1], e.Hello.Skeleton.Bones[2 * b + 1], "bone " + b + " child");
            }
        }

        [Test]
        public static void ClientMessagesRoundTrip()
        {
            byte[] ping = Codec.EncodePing(987654321, 17, 3);
            Envelope e = Codec.DecodeEnvelope(ping);
            Assert.Equal(PayloadCase.Ping, e.Payload, "payload");
            Assert.Equal(987654321L, e.Ping.ClientTimeUs, "client time");
            Assert.Equal(17UL, e.Ping.Nonce, "nonce");
            Assert.Equal(3UL, e.Sequence, "sequence");
            // the golden Ping written by Python has the same payload bytes: compare the decoded forms
            Envelope g = Load("ping");
            Assert.Equal(g.Ping.ClientTimeUs, e.Ping.ClientTimeUs, "same as the Python Ping");
            var s = new Subscribe { MaxRateHz = 5f, Token = "secret", JointsOff = true };
            s.Channels.Add(1); s.Channels.Add(3); s.PlayerIds.Add(3); s.PlayerIds.Add(7);
            Envelope es = Codec.DecodeEnvelope(Codec.EncodeSubscribe(s, 1, 5));
            List<string> a = Describe(es.Subscribe, ""), b = Describe(Load("subscribe").Subscribe, "");
            Assert.Equal(string.Join("|", b), string.Join("|", a), "Subscribe as Python writes it");
            var k = new Seek { TimeUs = 1765500002000000, RelativeUs = -500000, Speed = 1.5f, Pause = true, Resume = true, Token = "secret" };
            Envelope ek = Codec.DecodeEnvelope(Codec.EncodeSeek(k, 2, 5));
            Assert.Equal(string.Join("|", Describe(Load("seek").Seek, "")), string.Join("|", Describe(ek.Seek, "")), "Seek as Python writes it");
        }

        /// <summary>With COURTSIDE_UNITY_OUT set, write the client's encodings there for the Python side to decode
        /// (tests/unity/test_unity_core.py checks them with server/codec.py).</summary>
        [Test]
        public static void WriteClientMessagesForPython()
        {
            string dir = Environment.GetEnvironmentVariable("COURTSIDE_UNITY_OUT");
            if (string.IsNullOrEmpty(dir)) return;
            Directory.CreateDirectory(dir);
            File.WriteAllBytes(Path.Combine(dir, "ping.bin"), Codec.EncodePing(987654321, 17, 3));
            var s = new Subscribe { MaxRateHz = 5f, Token = "secret", JointsOff = true };
            s.Channels.Add(1); s.Channels.Add(3); s.PlayerIds.Add(3); s.PlayerIds.Add(700000);
            File.WriteAllBytes(Path.Combine(dir, "subscribe.bin"), Codec.EncodeSubscribe(s, 4, 1765500000000000));
            var k = new Seek { TimeUs = 1765500002000000, RelativeUs = -500000, Speed = 1.5f, Pause = true, Token = "secret" };
            File.WriteAllBytes(Path.Combine(dir, "seek.bin"), Codec.EncodeSeek(k, 5, 1765500000000001));
        }

        [Test]
        public static void MalformedInputNamesTheField()
        {
            byte[] good = File.ReadAllBytes(Path.Combine(TestRunner.GoldenDir, "frame.bin"));
            var cut = new byte[good.Length - 7];
            Array.Copy(good, cut, cut.Length);
            var ex = Assert.Throws<WireFormatException>(() => Codec.DecodeEnvelope(cut), "truncated frame");
            Assert.True(ex.Field.StartsWith("envelope", StringComparison.Ordinal), "field path: " + ex.Field);
            Assert.Throws<WireFormatException>(() => Codec.DecodeEnvelope(new byte[0]), "empty message");
            var e2 = Assert.Throws<WireFormatException>(() => Codec.DecodeEnvelope(new byte[] { 0x08, 0x01 }), "no payload");
            Assert.Equal("envelope.payload", e2.Field, "no payload field");
            // a PlayerState with 2 position values: frame(12) { players(2) { position_mm(3) packed [1, 2] } }: the
            // player is dropped (and named), the frame stands
            byte[] bad = { 0x62, 0x06, 0x12, 0x04, 0x1a, 0x02, 0x02, 0x04 };
            var counters = new DecodeCounters();
            Envelope e3 = Codec.DecodeEnvelope(bad, 0, bad.Length, counters);
            Assert.Equal(PayloadCase.Frame, e3.Payload, "the frame stands");
            Assert.Equal(0, e3.Frame.Players.Count, "the bad player is left out");
            Assert.Equal(1L, counters.DroppedPlayers, "counted");
            Assert.True(counters.LastDropped.StartsWith("envelope.frame.players[0].position_mm:", StringComparison.Ordinal),
                        "names the field: " + counters.LastDropped);
        }

        [Test]
        public static void UnknownFieldsAreSkipped()
        {
            byte[] good = File.ReadAllBytes(Path.Combine(TestRunner.GoldenDir, "pong.bin"));
            // append field 99 (varint) and field 98 (length-delimited, 3 bytes) at the envelope level
            var extra = new List<byte>(good) { 0x98, 0x06, 0x05, 0x92, 0x06, 0x03, 1, 2, 3 };
            Envelope e = Codec.DecodeEnvelope(extra.ToArray());
            Assert.Equal(PayloadCase.Pong, e.Payload, "payload still decoded");
            Assert.Equal(17UL, e.Pong.Nonce, "pong nonce");
        }
    }
}
