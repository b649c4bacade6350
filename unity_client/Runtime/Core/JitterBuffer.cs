// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;
using System.Collections.Generic;

namespace Courtside.Core
{
    /// <summary>How a sampled pose was obtained.</summary>
    public enum SampleKind
    {
        /// <summary>No frame at or before the requested time.</summary>
        Empty = 0,
        /// <summary>Between two buffered frames.</summary>
        Interpolated = 1,
        /// <summary>Past the newest frame, within <see cref="JitterBufferOptions.MaxExtrapolationUs"/>.</summary>
        Extrapolated = 2,
        /// <summary>Past the extrapolation limit: the pose is held where extrapolation stopped (stale).</summary>
        Held = 3,
        /// <summary>Exactly on a buffered frame (or before the oldest one: that frame is returned).</summary>
        Exact = 4,
    }

    /// <summary>Settings of a <see cref="JitterBuffer"/>.</summary>
    public sealed class JitterBufferOptions
    {
        /// <summary>How far behind the stream's newest capture time playback runs (µs). At 10 Hz it must cover one
        /// frame interval plus network jitter for playback to stay between two frames.</summary>
        public long DelayUs = 200000;
        /// <summary>Longest extrapolation past the newest frame (µs); about one missing frame at 10 Hz.</summary>
        public long MaxExtrapolationUs = 150000;
        /// <summary>Frames kept (oldest dropped first).</summary>
        public int Capacity = 32;
        /// <summary>Largest distance (m) the velocity (Hermite) curve may leave the straight line between two
        /// frames; guards against noisy tracker velocities.</summary>
        public float MaxCurveDeviationM = 0.04f;
        /// <summary>A jump of the stream's capture-vs-send lag larger than this (µs) means a seek or a new source:
        /// the buffer is cleared.</summary>
        public long DiscontinuityUs = 2000000;
    }

    /// <summary>
    /// Plays a 10 Hz full-state stream a configurable delay behind, interpolating between frames.
    ///
    /// Time: frames carry capture time c and send time s (server clock, µs). The buffer tracks
    /// <c>lag = min(s - c)</c> over recent frames (the server's own latency; huge and constant for a replay).
    /// With the Ping/Pong clock offset o (server - client), playback at client time t shows capture time
    /// <c>p = t + o - lag - DelayUs</c>.
    ///
    /// Interpolation between frames a (t0) and b (t1), u = (p - t0) / (t1 - t0), h = t1 - t0 in seconds: the centre
    /// follows the cubic Hermite curve through (x0, v0 h) and (x1, v1 h),
    /// <c>x(u) = (2u³-3u²+1) x0 + (u³-2u²+u) h v0 + (-2u³+3u²) x1 + (u³-u²) h v1</c>, its deviation from the straight
    /// line clamped to <see cref="JitterBufferOptions.MaxCurveDeviationM"/>; joints are blended linearly and then
    /// moved with the centre's deviation, so the body follows the curved path. Past the newest frame, x = x1 + v1 dt
    /// (joints moved with it) for dt up to <see cref="JitterBufferOptions.MaxExtrapolationUs"/>, then held.
    /// A player missing from the later frame is extrapolated from the earlier one; a player only in the later frame
    /// appears once playback reaches that frame.
    ///
    /// Steady state allocates nothing: frames taken from <see cref="RentFrame"/> are recycled once dropped, and
    /// <see cref="Sample"/> writes into states the buffer owns and reuses.
    /// </summary>
    public sealed class JitterBuffer
    {
        public readonly JitterBufferOptions Options;
        /// <summary>Client-to-server clock estimate (feed it Pongs and one-way samples).</summary>
        public readonly ClockOffset Clock;
        private readonly List<PlayerFrame> _frames = new List<PlayerFrame>();
        private readonly List<PlayerFrame> _free = new List<PlayerFrame>();
        private readonly List<PlayerState> _samples = new List<PlayerState>();
        private int _samplesUsed;
        private readonly long[] _lags = new long[64];
        private int _lagCount;
        private int _lagNext;

        /// <summary>Counters: frames accepted; refused as duplicates; arrived after playback had passed their capture
        /// time (kept, but too late to be interpolated to: raise the delay when this grows); buffer clears.</summary>
        public long Accepted, Duplicates, Late, Cleared;
        private long _lastSampleUs = long.MinValue;

        public JitterBuffer(JitterBufferOptions options = null, ClockOffset clock = null)
        {
            Options = options ?? new JitterBufferOptions();
            if (Options.Capacity < 2) throw new ArgumentException("Capacity must be at least 2", "options");
            if (Options.DelayUs < 0) throw new ArgumentException("DelayUs must not be negative", "options");
            Clock = clock ?? new ClockOffset();
        }

        public int Count { get { return _frames.Count; } }

        /// <summary>Newest buffered capture time (µs), or long.MinValue when empty.</summary>
        public long NewestCaptureUs { get { return _frames.Count > 0 ? _frames[_frames.Count - 1].CaptureUs : long.MinValue; } }

        /// <summary>Oldest buffered capture time (µs), or long.MinValue when empty.</summary>
        public long OldestCaptureUs { get { return _frames.Count > 0 ? _frames[0].CaptureUs : long.MinValue; } }

        /// <summary>The estimated server latency, send minus capture (µs); 0 before any frame with a send time.</summary>
        public long LagUs
        {
            get
            {
                if (_lagCount == 0) return 0;
                long m = long.MaxValue;
                for (int i = 0; i < _lagCount; i++) m = Math.Min(m, _lags[i]);
                return m;
            }
        }

        /// <summary>The capture time to show at client time <paramref name="clientNowUs"/>.</summary>
        public long PlaybackTimeUs(long clientNowUs) { return clientNowUs + Clock.OffsetUs - LagUs - Options.DelayUs; }

        /// <summary>Drop every frame and the lag estimate (after a seek or reconnect).</summary>
        public void Clear()
        {
            for (int i = 0; i < _frames.Count; i++) Recycle(_frames[i]);
            _frames.Clear();
            _lastSampleUs = long.MinValue;
            _lagCount = 0;
            _lagNext = 0;
            Cleared++;
        }

        /// <summary>Forget the lag estimate but keep the frames (after a replay pause, resume or speed change).</summary>
        public void ResetTiming()
        {
            _lagCount = 0;
            _lagNext = 0;
            _lastSampleUs = long.MinValue;
        }

        /// <summary>An empty frame to fill and <see cref="Add"/> (one the buffer dropped earlier, when there is one).</summary>
        public PlayerFrame RentFrame()
        {
            if (_free.Count == 0) return new PlayerFrame();
            PlayerFrame f = _free[_free.Count - 1];
            _free.RemoveAt(_free.Count - 1);
            return f;
        }

        private void Recycle(PlayerFrame f)
        {
            if (_free.Count >= Options.Capacity + 4) return;
            f.Recycle();
            _free.Add(f);
        }

        /// <summary>
        /// Add a frame (kept in capture-time order). Returns false for a duplicate capture time.
        /// </summary>
        /// <param name="frame">the frame; the buffer keeps the reference and reuses it once dropped (for
        /// <see cref="RentFrame"/>): do not modify or keep it afterwards</param>
        /// <param name="clientRecvUs">client clock at arrival, for the one-way clock estimate (0 to skip)</param>
        public bool Add(PlayerFrame frame, long clientRecvUs = 0)
        {
            if (frame == null) throw new ArgumentNullException("frame");
            if (frame.SendUs > 0)
            {
                long lag = frame.SendUs - frame.CaptureUs;
                if (_lagCount > 0 && Math.Abs(lag - LagUs) > Options.DiscontinuityUs) Clear();
                _lags[_lagNext] = lag;
                _lagNext = (_lagNext + 1) % _lags.Length;
                if (_lagCount < _lags.Length) _lagCount++;
                if (clientRecvUs > 0) Clock.AddOneWay(frame.SendUs, clientRecvUs);
            }
            if (_lastSampleUs != long.MinValue && frame.CaptureUs < _lastSampleUs) Late++;
            int i = _frames.Count;
            while (i > 0 && _frames[i - 1].CaptureUs > frame.CaptureUs) i--;
            if (i > 0 && _frames[i - 1].CaptureUs == frame.CaptureUs)
            {
                Duplicates++;
                if (!ReferenceEquals(_frames[i - 1], frame)) Recycle(frame);
                return false;
            }
            _frames.Insert(i, frame);
            Accepted++;
            while (_frames.Count > Options.Capacity) { Recycle(_frames[0]); _frames.RemoveAt(0); }
            return true;
        }

        /// <summary>Drop frames that playback has left behind (keeps the one at or before <paramref name="playUs"/>).</summary>
        public void Trim(long playUs)
        {
            while (_frames.Count > 2 && _frames[1].CaptureUs <= playUs) { Recycle(_frames[0]); _frames.RemoveAt(0); }
        }

        /// <summary>
        /// Sample every player at capture time <paramref name="playUs"/> into <paramref name="output"/>
        /// (cleared first). Its states belong to the buffer and are reused by the next call: copy what must last
        /// longer (<see cref="PlayerState.CopyFrom"/>). Allocates nothing in steady state.
        /// </summary>
        /// <returns>how the sample was made (see <see cref="SampleKind"/>)</returns>
        public SampleKind Sample(long playUs, Dictionary<int, PlayerState> output)
        {
            if (output == null) throw new ArgumentNullException("output");
            output.Clear();
            _samplesUsed = 0;
            if (playUs > _lastSampleUs) _lastSampleUs = playUs;
            int n = _frames.Count;
            if (n == 0) return SampleKind.Empty;
            if (playUs <= _frames[0].CaptureUs)
            {
                CopyAll(_frames[0], output);
                return SampleKind.Exact;
            }
            PlayerFrame last = _frames[n - 1];
            if (playUs >= last.CaptureUs)
            {
                long dt = playUs - last.CaptureUs;
                if (dt == 0) { CopyAll(last, output); return SampleKind.Exact; }
                bool held = dt > Options.MaxExtrapolationUs;
                long use = held ? Options.MaxExtrapolationUs : dt;
                foreach (var kv in last.Players) output[kv.Key] = ExtrapolateInto(kv.Value, use * 1e-6f, NextSample());
                return held ? SampleKind.Held : SampleKind.Extrapolated;
            }
            int hi = 1;
            while (_frames[hi].CaptureUs < playUs) hi++;
            PlayerFrame b = _frames[hi];
            PlayerFrame a = _frames[hi - 1];
            if (b.CaptureUs == playUs) { CopyAll(b, output); return SampleKind.Exact; }
            float h = (b.CaptureUs - a.CaptureUs) * 1e-6f;
            float u = (float)(playUs - a.CaptureUs) / (b.CaptureUs - a.CaptureUs);
            foreach (var kv in a.Players)
            {
                PlayerState sb;
                if (b.Players.TryGetValue(kv.Key, out sb))
                    output[kv.Key] = InterpolateInto(kv.Value, sb, u, h, Options.MaxCurveDeviationM, NextSample());
                else
                {
                    long dt = Math.Min(playUs - a.CaptureUs, Options.MaxExtrapolationUs);
                    output[kv.Key] = ExtrapolateInto(kv.Value, dt * 1e-6f, NextSample());
                }
            }
            return SampleKind.Interpolated;
        }

        private PlayerState NextSample()
        {
            if (_samplesUsed == _samples.Count) _samples.Add(new PlayerState());
            return _samples[_samplesUsed++];
        }

        private void CopyAll(PlayerFrame f, Dictionary<int, PlayerState> output)
        {
            foreach (var kv in f.Players)
            {
                PlayerState o = NextSample();
                o.CopyFrom(kv.Value);
                output[kv.Key] = o;
            }
        }

        /// <summary>Move a state along its velocity for <paramref name="dtS"/> seconds (joints with it).</summary>
        public static PlayerState Extrapolate(PlayerState s, float dtS) { return ExtrapolateInto(s, dtS, new PlayerState()); }

        /// <summary><see cref="Extrapolate"/> into <paramref name="o"/> (returned).</summary>
        public static PlayerState ExtrapolateInto(PlayerState s, float dtS, PlayerState o)
        {
            o.CopyFrom(s);
            if (!s.HasVelocity) return o;
            Vec3 d = s.Velocity * dtS;
            o.Position = s.Position + d;
            if (o.Joints != null) for (int j = 0; j < o.Joints.Length; j++) o.Joints[j] = s.Joints[j] + d;
            return o;
        }

        /// <summary>Interpolate two states of one player at fraction u of an interval of h seconds.</summary>
        public static PlayerState Interpolate(PlayerState a, PlayerState b, float u, float h, float maxDeviation)
        {
            return InterpolateInto(a, b, u, h, maxDeviation, new PlayerState());
        }

        /// <summary><see cref="Interpolate"/> into <paramref name="o"/> (returned; reset first).</summary>
        public static PlayerState InterpolateInto(PlayerState a, PlayerState b, float u, float h, float maxDeviation, PlayerState o)
        {
            o.Reset();
            o.Id = b.Id;
            o.HasVelocity = a.HasVelocity && b.HasVelocity;
            o.PoseState = u < 0.5f ? a.PoseState : b.PoseState;
            o.IdentityId = b.IdentityId;
            Vec3 line = Vec3.Lerp(a.Position, b.Position, u);
            Vec3 pos = line;
            if (o.HasVelocity)
            {
                float u2 = u * u, u3 = u2 * u;
                Vec3 curve = a.Position * (2 * u3 - 3 * u2 + 1) + a.Velocity * (h * (u3 - 2 * u2 + u))
                           + b.Position * (-2 * u3 + 3 * u2) + b.Velocity * (h * (u3 - u2));
                Vec3 dev = curve - line;
                float m = dev.Magnitude;
                if (m > maxDeviation) dev = dev * (maxDeviation / m);
                pos = line + dev;
                o.Velocity = Vec3.Lerp(a.Velocity, b.Velocity, u);
            }
            else
            {
                o.Velocity = h > 0 ? (b.Position - a.Position) / h : Vec3.Zero;
            }
            o.Position = pos;
            o.HeadingRad = LerpAngle(a.HeadingRad, b.HeadingRad, u);
            Vec3 shift = pos - line;
            if (a.Joints != null && b.Joints != null && a.Joints.Length == b.Joints.Length)
            {
                Vec3[] oj = o.PoseBuffer(a.Joints.Length);
                for (int j = 0; j < a.Joints.Length; j++) oj[j] = Vec3.Lerp(a.Joints[j], b.Joints[j], u) + shift;
            }
            else if (b.Joints != null || a.Joints != null)
            {
                // pose only in one frame: take the nearer one, moved with the centre.
                PlayerState src = (u < 0.5f && a.Joints != null) || b.Joints == null ? a : b;
                Vec3 d = pos - src.Position;
                Vec3[] oj = o.PoseBuffer(src.Joints.Length);
                for (int j = 0; j < src.Joints.Length; j++) oj[j] = src.Joints[j] + d;
            }
            if (a.Confidence != null && b.Confidence != null && a.Confidence.Length == b.Confidence.Length)
            {
                float[] oc = o.ConfidenceBuffer(a.Confidence.Length);
                for (int j = 0; j < a.Confidence.Length; j++) oc[j] = a.Confidence[j] + (b.Confidence[j] - a.Confidence[j]) * u;
            }
            return o;
        }

        /// <summary>Blend two angles (radians) along the shorter arc.</summary>
        public static float LerpAngle(float a, float b, float u)
        {
            double d = b - a;
            d = Math.IEEERemainder(d, 2 * Math.PI);
            return (float)(a + d * u);
        }
    }
}
