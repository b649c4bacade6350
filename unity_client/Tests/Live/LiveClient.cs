// A console viewer built from Runtime/Core: connects to a live `courtside serve`, plays the stream through the
// jitter buffer at 60 Hz as the Unity client does, and checks the played joints against the server's frames.
//
//   mono LiveClient.exe ws://127.0.0.1:8765/ [frames=120] [delay_ms=200] [timeout_s=90]
//
// Checks (exit 1 when one fails): at least `frames` server frames played; every played joint within 5 cm of
// the server's motion (the straight line between the two server frames around the playback time); sampled
// exactly at each server frame's capture time, the played joints equal that frame's (within 5 cm, in practice
// the 1 mm wire step); at least 90 % of render ticks interpolated (the delay and clock offset keep playback
// between frames: counted over ticks that two server frames bracket, since a stalled source leaves gaps no delay
// can fill); no malformed message. Also measured (printed, not checked): the error of interpolating
// across a dropped frame (every odd frame withheld from a second buffer) and of extrapolating one frame ahead.
// The last line is a JSON summary.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.Linq;
using System.Threading;
using Courtside.Core;
using Courtside.Core.Wire;

namespace Courtside.Core.Live
{
    public static class LiveClient
    {
        private const float Tolerance = 0.05f;

        public static int Main(string[] args)
        {
            if (args.Length < 1 || args[0] == "--help" || args[0] == "-h")
            {
                Console.WriteLine("usage: mono LiveClient.exe ws://HOST:PORT/ [frames=120] [delay_ms=200] [timeout_s=90]");
                return args.Length < 1 ? 2 : 0;
            }
            var url = new Uri(args[0]);
            int want = args.Length > 1 ? int.Parse(args[1], CultureInfo.InvariantCulture) : 120;
            long delayUs = (args.Length > 2 ? long.Parse(args[2], CultureInfo.InvariantCulture) : 200) * 1000;
            int timeoutS = args.Length > 3 ? int.Parse(args[3], CultureInfo.InvariantCulture) : 90;

            Func<long> clock = MonotonicClock.NowUs;
            var client = new StreamClient(url, new StreamClientOptions { PingIntervalMs = 500 }, clock);
            var jb = new JitterBuffer(new JitterBufferOptions { DelayUs = delayUs, Capacity = 64 });
            var loo = new JitterBuffer(new JitterBufferOptions { DelayUs = delayUs, Capacity = 64, MaxExtrapolationUs = 250000 });
            var truth = new SortedList<long, PlayerFrame>();
            var kinds = new Dictionary<SampleKind, int>();
            var sample = new Dictionary<int, PlayerState>();
            var errLine = new List<double>();
            var errExact = new List<double>();
            var errLoo = new List<double>();
            var errExtrap = new List<double>();
            var looDone = new HashSet<long>();
            var meanLoo = new List<double>();
            var arrival = new List<double>();
            var tickLog = new List<KeyValuePair<long, SampleKind>>();
            var meanExtrap = new List<double>();
            uint unit = 1000;
            bool hello = false;
            int pongs = 0;
            long firstPlayed = long.MinValue, lastP = long.MinValue;
            int played = 0;
            client.Start();
            long start = clock();
            Console.Error.WriteLine("live: connecting to " + url);
            while (played < want)
            {
                if (clock() - start > timeoutS * 1000000L)
                {
                    Console.Error.WriteLine("live: timed out after " + timeoutS + " s (" + played + " frames played, state "
                        + client.State + ", last error: " + client.LastError + ")");
                    break;
                }
                client.Drain(r =>
                {
                    Envelope e = r.Envelope;
                    switch (e.Payload)
                    {
                        case PayloadCase.Hello:
                            hello = true;
                            if (e.Hello.PositionUnitUm != 0) unit = e.Hello.PositionUnitUm;
                            break;
                        case PayloadCase.Pong:
                            jb.Clock.AddRoundTrip(e.Pong.ClientTimeUs, e.Pong.ServerReceiveTimeUs, e.SendTimeUs, r.ClientRecvUs);
                            pongs++;
                            break;
                        case PayloadCase.Frame:
                            {
                                PlayerFrame f = StreamConvert.ToPlayerFrame(e.Frame, e.CaptureTimeUs, e.SendTimeUs, unit);
                                if (truth.Count > 0)
                                {
                                    // extrapolation one frame ahead, measured before the frame enters the buffer
                                    var pred = new Dictionary<int, PlayerState>();
                                    PlayerFrame prev = truth.Values[truth.Count - 1];
                                    if (f.CaptureUs > prev.CaptureUs && f.CaptureUs - prev.CaptureUs < 250000)
                                    {
                                        foreach (var kv in prev.Players)
                                            pred[kv.Key] = JitterBuffer.Extrapolate(kv.Value, (f.CaptureUs - prev.CaptureUs) * 1e-6f);
                                        double m = MaxJointError(pred, f.Players);
                                        if (m >= 0) { errExtrap.Add(m); meanExtrap.Add(MeanJointError(pred, f.Players)); }
                                    }
                                }
                                jb.Add(f.Clone(), r.ClientRecvUs);   // the buffer reuses what it drops: keep our own
                                if (jb.Clock.HasRoundTrip) arrival.Add((r.ClientRecvUs + jb.Clock.OffsetUs - f.CaptureUs) * 1e-3);
                                if (!truth.ContainsKey(f.CaptureUs)) truth.Add(f.CaptureUs, f);
                                if (f.FrameId % 2 == 0) loo.Add(f.Clone());   // odd frames are withheld from it
                                break;
                            }
                    }
                });
                // leave-one-out: every odd frame with both even neighbours present
                for (int i = 1; i + 1 < truth.Count; i++)
                {
                    PlayerFrame mid = truth.Values[i];
                    if (mid.FrameId % 2 == 0 || mid.Players.Count == 0 || looDone.Contains(mid.CaptureUs)) continue;
                    PlayerFrame a = truth.Values[i - 1], b = truth.Values[i + 1];
                    if (a.FrameId % 2 != 0 || b.FrameId % 2 != 0) continue;
                    var o = new Dictionary<int, PlayerState>();
                    loo.Sample(mid.CaptureUs, o);
                    double m = MaxJointError(o, mid.Players);
                    if (m >= 0) { errLoo.Add(m); meanLoo.Add(MeanJointError(o, mid.Players)); }
                    looDone.Add(mid.CaptureUs);
                }

                long now = clock();
                long p = jb.PlaybackTimeUs(now);
                if (jb.Count > 0 && p >= jb.OldestCaptureUs)
                {
                    SampleKind k = jb.Sample(p, sample);
                    if (firstPlayed == long.MinValue) firstPlayed = p;
                    kinds[k] = (kinds.ContainsKey(k) ? kinds[k] : 0) + 1;
                    tickLog.Add(new KeyValuePair<long, SampleKind>(p, k));
                    if (k == SampleKind.Interpolated)
                    {
                        int hi = Upper(truth, p);
                        if (hi > 0 && hi < truth.Count)
                        {
                            PlayerFrame a = truth.Values[hi - 1], b = truth.Values[hi];
                            float u = (float)(p - a.CaptureUs) / (b.CaptureUs - a.CaptureUs);
                            double worst = 0;
                            foreach (var kv in sample)
                            {
                                PlayerState sa, sb;
                                if (kv.Value.Joints == null || !a.Players.TryGetValue(kv.Key, out sa) || !b.Players.TryGetValue(kv.Key, out sb)) continue;
                                if (sa.Joints == null || sb.Joints == null) continue;
                                for (int j = 0; j < 15; j++)
                                    worst = Math.Max(worst, Vec3.Distance(kv.Value.Joints[j], Vec3.Lerp(sa.Joints[j], sb.Joints[j], u)));
                            }
                            errLine.Add(worst);
                        }
                    }
                    // server frames whose capture time playback passed since the last tick: sample exactly there
                    if (lastP != long.MinValue)
                    {
                        foreach (long t in truth.Keys.Where(t => t > lastP && t <= p).ToList())
                        {
                            var o = new Dictionary<int, PlayerState>();
                            jb.Sample(t, o);
                            double m = MaxJointError(o, truth[t].Players);
                            if (m >= 0) errExact.Add(m);
                            played++;
                        }
                    }
                    lastP = p;
                    jb.Trim(p - 500000);
                }
                Thread.Sleep(16);
            }
            client.Stop();

            int ticks = kinds.Values.Sum();
            // ticks the server's frames bracket (two frames at most 250 ms apart around the playback time, as known
            // at the end): those should have been interpolated. Ticks inside a gap of the source itself (a stalled
            // simulator on a busy machine) can only be extrapolated or held, whatever the delay.
            int bracketed = 0, interp = 0;
            var gaps = new List<double>();
            for (int i = 1; i < truth.Count; i++) gaps.Add((truth.Keys[i] - truth.Keys[i - 1]) * 1e-3);
            foreach (var tk in tickLog)
            {
                int hi = Upper(truth, tk.Key);
                if (hi <= 0 || hi >= truth.Count || truth.Keys[hi] - truth.Keys[hi - 1] > 250000) continue;
                bracketed++;
                if (tk.Value == SampleKind.Interpolated) interp++;
            }
            double interpFrac = bracketed > 0 ? (double)interp / bracketed : 0;
            var failures = new List<string>();
            if (!hello) failures.Add("no Hello received");
            if (played < want) failures.Add("played " + played + " of " + want + " frames");
            if (errLine.Count == 0 || errLine.Max() > Tolerance) failures.Add("played joints off the server's motion by " + Max(errLine) + " m");
            if (errExact.Count == 0 || errExact.Max() > Tolerance) failures.Add("joints at server frame times off by " + Max(errExact) + " m");
            if (interpFrac < 0.9) failures.Add("only " + (100 * interpFrac).ToString("F1", CultureInfo.InvariantCulture) + " % of bracketed ticks interpolated");
            if (client.Malformed > 0) failures.Add(client.Malformed + " malformed messages");

            string json = "{" + string.Join(", ", new[]
            {
                Kv("frames_played", played), Kv("frames_received", truth.Count), Kv("render_ticks", ticks), Kv("bracketed_ticks", bracketed),
                Kv("capture_interval_ms_median", Pct(gaps, 0.5)), Kv("capture_interval_ms_max", Max(gaps)),
                Kv("interpolated_fraction", interpFrac), Kv("extrapolated_ticks", Get(kinds, SampleKind.Extrapolated)),
                Kv("held_ticks", Get(kinds, SampleKind.Held)), Kv("pongs", pongs),
                Kv("clock_offset_us", jb.Clock.OffsetUs), Kv("best_rtt_us", jb.Clock.BestRoundTripUs), Kv("server_lag_us", jb.LagUs),
                Kv("delay_us", delayUs), Kv("max_error_vs_server_motion_m", Max(errLine)),
                Kv("error_vs_server_motion_m_median", Pct(errLine, 0.5)), Kv("error_vs_server_motion_m_p95", Pct(errLine, 0.95)),
                Kv("max_error_at_frames_m", Max(errExact)),
                Kv("dropped_frame_mean_joint_error_m", Mean(meanLoo)), Kv("dropped_frame_max_joint_error_m_median", Pct(errLoo, 0.5)),
                Kv("dropped_frame_max_joint_error_m_p95", Pct(errLoo, 0.95)), Kv("dropped_frames_measured", errLoo.Count),
                Kv("extrapolation_mean_joint_error_m", Mean(meanExtrap)), Kv("extrapolation_max_joint_error_m_median", Pct(errExtrap, 0.5)),
                Kv("extrapolation_max_joint_error_m_p95", Pct(errExtrap, 0.95)),
                Kv("arrival_latency_ms_median", Pct(arrival, 0.5)), Kv("arrival_latency_ms_p95", Pct(arrival, 0.95)),
                Kv("arrival_latency_ms_max", Max(arrival)), Kv("late_frames", jb.Late),
                Kv("malformed", client.Malformed), Kv("dropped_from_queue", client.Dropped), Kv("connections", client.Connections),
                "\"failures\": [" + string.Join(", ", failures.Select(f => "\"" + f.Replace("\"", "'") + "\"")) + "]",
            }) + "}";
            Console.WriteLine((failures.Count == 0 ? "live: OK, " : "live: FAILED (" + string.Join("; ", failures) + "), ")
                + played + " frames played, " + (100 * interpFrac).ToString("F1", CultureInfo.InvariantCulture) + " % of ticks interpolated, max error "
                + (Max(errLine) * 100).ToString("F2", CultureInfo.InvariantCulture) + " cm");
            Console.WriteLine(json);
            return failures.Count == 0 ? 0 : 1;
        }

        /// <summary>Index of the first truth frame with capture time &gt; t.</summary>
        private static int Upper(SortedList<long, PlayerFrame> truth, long t)
        {
            IList<long> keys = truth.Keys;
            int lo = 0, hi = keys.Count;
            while (lo < hi) { int m = (lo + hi) / 2; if (keys[m] <= t) lo = m + 1; else hi = m; }
            return lo;
        }

        /// <summary>Largest joint distance between two player sets over players with joints in both; -1 if none.</summary>
        private static double MaxJointError(Dictionary<int, PlayerState> got, Dictionary<int, PlayerState> want)
        {
            double worst = -1;
            foreach (var kv in want)
            {
                PlayerState g;
                if (kv.Value.Joints == null || !got.TryGetValue(kv.Key, out g) || g.Joints == null) continue;
                for (int j = 0; j < 15; j++) worst = Math.Max(worst, Vec3.Distance(g.Joints[j], kv.Value.Joints[j]));
            }
            return worst;
        }

        /// <summary>Mean joint distance over players with joints in both sets; -1 if none.</summary>
        private static double MeanJointError(Dictionary<int, PlayerState> got, Dictionary<int, PlayerState> want)
        {
            double sum = 0;
            int n = 0;
            foreach (var kv in want)
            {
                PlayerState g;
                if (kv.Value.Joints == null || !got.TryGetValue(kv.Key, out g) || g.Joints == null) continue;
                for (int j = 0; j < 15; j++) { sum += Vec3.Distance(g.Joints[j], kv.Value.Joints[j]); n++; }
            }
            return n > 0 ? sum / n : -1;
        }

        private static double Mean(List<double> v) { return v.Count > 0 ? v.Average() : double.NaN; }

        private static double Max(List<double> v) { return v.Count > 0 ? v.Max() : double.NaN; }

        private static double Pct(List<double> v, double q)
        {
            if (v.Count == 0) return double.NaN;
            var s = v.OrderBy(x => x).ToList();
            return s[Math.Min(s.Count - 1, (int)Math.Floor(q * (s.Count - 1) + 0.5))];
        }

        private static int Get(Dictionary<SampleKind, int> d, SampleKind k) { return d.ContainsKey(k) ? d[k] : 0; }

        private static string Kv(string k, double v)
        {
            return "\"" + k + "\": " + (double.IsNaN(v) ? "null" : v.ToString("R", CultureInfo.InvariantCulture));
        }

        private static string Kv(string k, long v) { return "\"" + k + "\": " + v.ToString(CultureInfo.InvariantCulture); }
    }
}
