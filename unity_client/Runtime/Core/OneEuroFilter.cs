// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>
    /// The One Euro filter (Casiez, Roussel, Vogel, CHI 2012): an exponential low-pass whose cut-off rises with speed,
    /// so slow motion is smoothed hard (no jitter) and fast motion follows with little lag.
    /// Per sample at interval dt: <c>dx = lowpass(dx_raw, alpha(dCutoff))</c>,
    /// <c>cutoff = minCutoff + beta |dx|</c>, <c>x = lowpass(x_raw, alpha(cutoff))</c>,
    /// with <c>alpha(fc) = 1 / (1 + 1 / (2 pi fc dt))</c>.
    /// </summary>
    public sealed class OneEuroFilter
    {
        /// <summary>Cut-off (Hz) at rest: lower = smoother, more lag when slow.</summary>
        public float MinCutoff;
        /// <summary>Speed coefficient: higher = less lag when fast.</summary>
        public float Beta;
        /// <summary>Cut-off (Hz) of the derivative's own low-pass.</summary>
        public float DCutoff;
        private bool _has;
        private Vec3 _x;
        private Vec3 _dx;

        public OneEuroFilter(float minCutoff = 1.5f, float beta = 0.5f, float dCutoff = 1.0f)
        {
            if (minCutoff <= 0 || dCutoff <= 0) throw new ArgumentException("cut-offs must be positive");
            MinCutoff = minCutoff;
            Beta = beta;
            DCutoff = dCutoff;
        }

        private static float Alpha(float cutoff, float dt)
        {
            double tau = 1.0 / (2 * Math.PI * cutoff);
            return (float)(1.0 / (1.0 + tau / dt));
        }

        /// <summary>Filter one sample taken <paramref name="dtS"/> seconds after the previous one.</summary>
        public Vec3 Filter(Vec3 x, float dtS)
        {
            if (!_has || dtS <= 0f)
            {
                if (!_has) { _x = x; _dx = Vec3.Zero; _has = true; }
                return _x;
            }
            Vec3 rawDx = (x - _x) / dtS;
            _dx = Vec3.Lerp(_dx, rawDx, Alpha(DCutoff, dtS));
            float cutoff = MinCutoff + Beta * _dx.Magnitude;
            _x = Vec3.Lerp(_x, x, Alpha(cutoff, dtS));
            return _x;
        }

        public void Reset() { _has = false; }
    }
}
