// Vectors, quaternions, the court -> Unity conversion and the One Euro filter.
using System;

namespace Courtside.Core.Tests
{
    public static class MathTests
    {
        [Test]
        public static void CourtToUnityHandCheckedPoint()
        {
            // court (x along the long axis, y across, z up) -> Unity (x, z, y): hand-checked.
            Vec3 u = CourtFrame.ToUnity(12.5, -3.25, 1.8);
            Assert.Near(new Vec3(12.5f, 1.8f, -3.25f), u, 1e-6f, "court (12.5, -3.25, 1.8)");
            Assert.Near(new Vec3(1.234f, 0.9f, -0.567f), CourtFrame.MillimetresToUnity(1234, -567, 900), 1e-6f, "mm");
            double x, y, z;
            CourtFrame.ToCourt(u, out x, out y, out z);
            Assert.Near(12.5, x, 1e-6, "back x"); Assert.Near(-3.25, y, 1e-6, "back y"); Assert.Near(1.8, z, 1e-6, "back z");
            // a player facing court +y (heading 90°) faces Unity +z: yaw 0; facing court +x (heading 0) = yaw 90.
            Assert.Near(0.0, CourtFrame.HeadingToUnityYawDeg(Math.PI / 2), 1e-4, "heading 90° -> yaw 0");
            Assert.Near(90.0, CourtFrame.HeadingToUnityYawDeg(0.0), 1e-4, "heading 0 -> yaw 90");
            Assert.Near(180.0, CourtFrame.HeadingToUnityYawDeg(-Math.PI / 2), 1e-4, "heading -90° -> yaw 180");
            // yaw rotation of Unity's forward gives the heading direction
            for (double h = -3; h < 3.2; h += 0.7)
            {
                Vec3 d = Quat.Euler(0f, CourtFrame.HeadingToUnityYawDeg(h), 0f) * Vec3.Forward;
                Assert.Near(CourtFrame.HeadingToUnityDirection(h), d, 1e-4f, "yaw matches heading " + h);
            }
            // handedness: court left of a player facing +x is +y; Unity's right of a player facing +x is -z.
            Vec3 right = Vec3.Cross(Vec3.Up, CourtFrame.ToUnity(1, 0, 0));
            Assert.Near(CourtFrame.ToUnity(0, -1, 0), right, 1e-6f, "right stays right");
        }

        [Test]
        public static void LookRotationMatchesUnity()
        {
            Quat q = Quat.LookRotation(new Vec3(1, 0, 0), Vec3.Up);
            Assert.Near(new Vec3(1, 0, 0), q * Vec3.Forward, 1e-5f, "forward");
            Assert.Near(Vec3.Up, q * Vec3.Up, 1e-5f, "up");
            Assert.Near(new Vec3(0, 0, -1), q * Vec3.Right, 1e-5f, "right (left-handed)");
            // same as Unity's Quaternion.Euler(0, 90, 0) = (0, 0.7071, 0, 0.7071)
            Assert.Near(0.70710678, q.y, 1e-5, "y"); Assert.Near(0.70710678, q.w, 1e-5, "w");
            var rng = new Random(4);
            for (int i = 0; i < 200; i++)
            {
                var f = new Vec3((float)rng.NextDouble() - 0.5f, (float)rng.NextDouble() - 0.5f, (float)rng.NextDouble() - 0.5f);
                var u = new Vec3((float)rng.NextDouble() - 0.5f, (float)rng.NextDouble() - 0.5f, (float)rng.NextDouble() - 0.5f);
                Quat r = Quat.LookRotation(f, u);
                Assert.True(Vec3.AngleDeg(r * Vec3.Forward, f) < 0.05f, "forward lands on f");
                Assert.True(Vec3.Dot(r * Vec3.Up, u) >= -1e-4f, "up toward the hint");
                Quat back = r.Inverse * r;
                Assert.True(Quat.AngleDeg(back, Quat.Identity) < 0.05f, "inverse");
            }
            // degenerate: up parallel to forward still gives a valid rotation
            Quat d = Quat.LookRotation(Vec3.Up, Vec3.Up);
            Assert.True(Vec3.AngleDeg(d * Vec3.Forward, Vec3.Up) < 0.05f, "degenerate up");
        }

        [Test]
        public static void EulerAndSlerp()
        {
            Quat a = Quat.Euler(0f, 0f, 0f), b = Quat.Euler(0f, 90f, 0f);
            Quat m = Quat.Slerp(a, b, 0.5f);
            Assert.Near(45.0, Quat.AngleDeg(a, m), 1e-3, "halfway");
            // pitch positive looks down (Unity)
            Vec3 f = Quat.Euler(30f, 0f, 0f) * Vec3.Forward;
            Assert.True(f.y < -0.49f && f.y > -0.51f, "pitch 30 looks down: " + f);
        }

        [Test]
        public static void OneEuroSmoothsJitterAndFollowsMotion()
        {
            var rng = new Random(1);
            var f = new OneEuroFilter(1.5f, 0.5f);
            double rawVar = 0, outVar = 0;
            for (int i = 0; i < 600; i++)
            {
                var noisy = new Vec3((float)(rng.NextDouble() - 0.5) * 0.02f, 1f, 0f);
                Vec3 o = f.Filter(noisy, 1f / 60f);
                if (i > 60) { rawVar += noisy.x * noisy.x; outVar += (o.x) * (o.x); }
            }
            Assert.True(outVar < rawVar * 0.25, "jitter reduced to < 25 % variance: " + outVar / rawVar);
            // a step of 1 m: after 0.5 s the output has almost arrived (speed raises the cut-off)
            var g = new OneEuroFilter(1.5f, 0.5f);
            g.Filter(Vec3.Zero, 1f / 60f);
            Vec3 last = Vec3.Zero;
            for (int i = 0; i < 30; i++) last = g.Filter(new Vec3(1f, 0f, 0f), 1f / 60f);
            Assert.True(last.x > 0.95f, "follows a step within 0.5 s: " + last.x);
        }
    }
}
