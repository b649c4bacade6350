// Speed of Courtside.Core's per-frame work under mono: decode a Frame, sample the jitter buffer, retarget.
//   mono CoreBench.exe GOLDEN_DIR [seconds_per_case=1]     (or: unity_client/Tests/run.sh bench)
// Prints one line per case and a JSON summary (microseconds per call, median of 5 runs).
using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.Globalization;
using System.IO;
using System.Linq;
using Courtside.Core;
using Courtside.Core.Wire;

namespace Courtside.Core.Bench
{
    public static class CoreBench
    {
        public static int Main(string[] args)
        {
            string golden = args.Length > 0 ? args[0] : "golden";
            double seconds = args.Length > 1 ? double.Parse(args[1], CultureInfo.InvariantCulture) : 1.0;
            byte[] frameBytes = File.ReadAllBytes(Path.Combine(golden, "frame.bin"));
            Envelope env = Codec.DecodeEnvelope(frameBytes);
            var results = new List<string>();

            results.Add(Case("decode_frame_us", "decode frame.bin (" + frameBytes.Length + " B, 4 players, 2 posed)", seconds,
                () => Codec.DecodeEnvelope(frameBytes)));
            results.Add(Case("to_player_frame_us", "convert it to Unity metres", seconds,
                () => StreamConvert.ToPlayerFrame(env.Frame, env.CaptureTimeUs, env.SendTimeUs)));

            // a 10-player buffer of 32 frames at 10 Hz, all posed
            var jb = new JitterBuffer(new JitterBufferOptions { Capacity = 32 });
            var rng = new Random(1);
            for (int f = 0; f < 32; f++)
            {
                var pf = new PlayerFrame { FrameId = f, CaptureUs = f * 100000L, SendUs = f * 100000L + 2000 };
                for (int p = 0; p < 10; p++)
                {
                    var s = new PlayerState { Id = p, Position = new Vec3(p + 0.3f * f, 0.9f, 0f), Velocity = new Vec3(3f, 0f, 0f), HasVelocity = true, Joints = new Vec3[15] };
                    for (int j = 0; j < 15; j++) s.Joints[j] = s.Position + new Vec3((float)rng.NextDouble() * 0.3f, j * 0.1f, 0f);
                    pf.Players[p] = s;
                }
                jb.Add(pf);
            }
            var output = new Dictionary<int, PlayerState>();
            long t = 1000000;
            results.Add(Case("sample_10_players_us", "jitter buffer: sample 10 posed players", seconds, () =>
            {
                jb.Sample(t, output);
                t += 16667;
                if (t > 3000000) t = 1000000;
            }));

            Vec3[] bind = TPose();
            var bindRot = new Quat[Retargeter.BoneCount];
            for (int b = 0; b < bindRot.Length; b++) bindRot[b] = Quat.Euler(b * 10f, b * 20f, b * 5f);
            var rt = new Retargeter(bind, bindRot, new[] { 1.5f, 0.5f });
            var rot = new Quat[Retargeter.BoneCount];
            Vec3[] pose = (Vec3[])bind.Clone();
            results.Add(Case("retarget_player_us", "retarget one player (11 bones, One Euro on)", seconds, () =>
            {
                pose[Skeleton.LWrist].y += 0.0001f;
                rt.Solve(pose, rot, 1f / 60f);
            }));
            // garbage: bytes allocated per call after a warm-up (GC.GetAllocatedBytesForCurrentThread)
            Envelope reuse = null;
            results.Add(Alloc("alloc_decode_fresh_b", "decode frame.bin into a new Envelope", () => Codec.DecodeEnvelope(frameBytes)));
            results.Add(Alloc("alloc_decode_reuse_b", "decode frame.bin into a reused Envelope",
                () => { reuse = Codec.DecodeEnvelope(frameBytes, 0, frameBytes.Length, null, reuse); }));
            results.Add(Alloc("alloc_sample_10_players_b", "jitter buffer: sample 10 posed players", () => jb.Sample(1500000, output)));
            results.Add(Alloc("alloc_retarget_player_b", "retarget one player", () => rt.Solve(pose, rot, 1f / 60f)));
            long max;
            double mean;
            Courtside.Core.Tests.AllocationTests.Loop loop;
            Courtside.Core.Tests.AllocationTests.Measure(10, out max, out mean, out loop);
            Console.Error.WriteLine("render frame at 22 players (decode 10 Hz, sample, pose hold, retarget at 90 Hz): max " + max + " B, mean " + mean.ToString("F1") + " B");
            results.Add("\"alloc_render_frame_22_players_max_b\": " + max);
            results.Add("\"alloc_render_frame_22_players_mean_b\": " + mean.ToString("F1", CultureInfo.InvariantCulture));
            Type mono = Type.GetType("Mono.Runtime");
            object name = mono != null ? mono.GetMethod("GetDisplayName", System.Reflection.BindingFlags.NonPublic | System.Reflection.BindingFlags.Static).Invoke(null, null) : null;
            Console.WriteLine("{" + string.Join(", ", results) + ", \"runtime\": \"" + (name != null ? "mono " + name : ".NET " + Environment.Version) + "\"}");
            return 0;
        }

        private static string Alloc(string key, string what, Action a)
        {
            for (int i = 0; i < 200; i++) a();
            const int n = 2000;
            long before = GC.GetAllocatedBytesForCurrentThread();
            for (int i = 0; i < n; i++) a();
            double per = (GC.GetAllocatedBytesForCurrentThread() - before) / (double)n;
            Console.Error.WriteLine(what + ": " + per.ToString("F1", CultureInfo.InvariantCulture) + " B per call");
            return "\"" + key + "\": " + per.ToString("F1", CultureInfo.InvariantCulture);
        }

        private static string Case(string key, string what, double seconds, Action a)
        {
            for (int i = 0; i < 200; i++) a(); // warm up the JIT
            var runs = new List<double>();
            for (int r = 0; r < 5; r++)
            {
                long n = 0;
                var sw = Stopwatch.StartNew();
                while (sw.Elapsed.TotalSeconds < seconds / 5)
                {
                    for (int i = 0; i < 100; i++) a();
                    n += 100;
                }
                runs.Add(sw.Elapsed.TotalMilliseconds * 1000.0 / n);
            }
            double med = runs.OrderBy(x => x).ElementAt(2);
            Console.Error.WriteLine(what + ": " + med.ToString("F2", CultureInfo.InvariantCulture) + " µs");
            return "\"" + key + "\": " + med.ToString("F3", CultureInfo.InvariantCulture);
        }

        private static Vec3[] TPose()
        {
            var j = new Vec3[15];
            j[Skeleton.MidHip] = new Vec3(0f, 1.0f, 0f); j[Skeleton.Neck] = new Vec3(0f, 1.5f, 0f); j[Skeleton.Nose] = new Vec3(0f, 1.62f, 0.1f);
            j[Skeleton.LShoulder] = new Vec3(-0.2f, 1.45f, 0f); j[Skeleton.LElbow] = new Vec3(-0.48f, 1.45f, 0f); j[Skeleton.LWrist] = new Vec3(-0.74f, 1.45f, 0f);
            j[Skeleton.RShoulder] = new Vec3(0.2f, 1.45f, 0f); j[Skeleton.RElbow] = new Vec3(0.48f, 1.45f, 0f); j[Skeleton.RWrist] = new Vec3(0.74f, 1.45f, 0f);
            j[Skeleton.LHip] = new Vec3(-0.1f, 0.95f, 0f); j[Skeleton.LKnee] = new Vec3(-0.1f, 0.52f, 0f); j[Skeleton.LAnkle] = new Vec3(-0.1f, 0.09f, 0f);
            j[Skeleton.RHip] = new Vec3(0.1f, 0.95f, 0f); j[Skeleton.RKnee] = new Vec3(0.1f, 0.52f, 0f); j[Skeleton.RAnkle] = new Vec3(0.1f, 0.09f, 0f);
            return j;
        }
    }
}
