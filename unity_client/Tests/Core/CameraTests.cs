// Each viewing mode: orbit, free, follow, first person.
using System;

namespace Courtside.Core.Tests
{
    public static class CameraTests
    {
        [Test]
        public static void OrbitLooksAtTheTarget()
        {
            var o = new OrbitCamera { Target = new Vec3(0f, 1f, 0f), YawDeg = 0f, PitchDeg = 0f, Distance = 10f };
            CameraPose p = o.Pose();
            Assert.Near(new Vec3(0f, 1f, -10f), p.Position, 1e-4f, "yaw 0 pitch 0: behind -Z");
            Assert.Near(Vec3.Forward, p.Forward, 1e-4f, "looking +Z");
            o.YawDeg = 90f; o.PitchDeg = 45f;
            p = o.Pose();
            float s = 10f * (float)Math.Sqrt(0.5);
            Assert.Near(new Vec3(-s, 1f + s, 0f), p.Position, 1e-3f, "yaw 90 pitch 45");
            Assert.True(Vec3.AngleDeg(p.Forward, o.Target - p.Position) < 0.05f, "looks at the target");
            o.Rotate(0f, 80f, 0.01f);
            Assert.Near(o.MaxPitchDeg, o.PitchDeg, 1e-4, "pitch clamped");
            Assert.Near(o.MinDistance, o.Distance, 1e-4, "distance clamped");
        }

        [Test]
        public static void FreeMovesInItsOwnAxes()
        {
            var f = new FreeCamera { Position = new Vec3(0f, 2f, 0f) };
            f.Look(90f, 0f);                       // face +X
            f.Move(new Vec3(0f, 0f, 3f));          // 3 m forward
            Assert.Near(new Vec3(3f, 2f, 0f), f.Pose().Position, 1e-4f, "forward along +X");
            f.Move(new Vec3(1f, 0f, 0f));          // 1 m right of +X is -Z
            Assert.Near(new Vec3(3f, 2f, -1f), f.Pose().Position, 1e-4f, "right");
            f.Look(0f, 89f);
            f.Move(new Vec3(0f, 0f, 10f));         // dive: stops at the floor margin
            Assert.Near(f.MinHeight, f.Pose().Position.y, 1e-4, "never below the floor");
            f.Look(0f, 500f);
            Assert.Near(89.0, f.PitchDeg, 1e-4, "pitch clamped");
        }

        [Test]
        public static void FollowSitsBehindAndLooksAhead()
        {
            var c = new FollowCamera();
            var v = new Vec3(5f, 0f, 0f);                    // running along +X
            Vec3 player = Vec3.Zero;
            CameraPose p = c.Update(player, v, Vec3.Forward, 0f);
            Assert.Near(new Vec3(-c.Back, c.Height, 0f), p.Position, 1e-4f, "behind (-X) and above");
            Assert.True(p.Forward.x > 0.8f && p.Forward.y < 0f, "looking where the player runs, slightly down: " + p.Forward);
            // the player turns to run along +Z: the camera swings round smoothly (not in one frame), then settles
            var v2 = new Vec3(0f, 0f, 5f);
            CameraPose q = c.Update(player, v2, Vec3.Forward, 1f / 60f);
            Assert.True(Vec3.Distance(q.Position, p.Position) < 0.5f, "smoothed: one frame moves < 0.5 m");
            for (int i = 0; i < 240; i++) { player = player + v2 * (1f / 60f); q = c.Update(player, v2, Vec3.Forward, 1f / 60f); }
            Vec3 want = player - new Vec3(0f, 0f, c.Back) + new Vec3(0f, c.Height, 0f);
            Assert.Near(want, q.Position, 0.01f, "settled behind the new direction, not trailing the runner");
            // standing still: the facing direction decides
            var c2 = new FollowCamera();
            CameraPose r = c2.Update(Vec3.Zero, Vec3.Zero, new Vec3(-1f, 0f, 0f), 0f);
            Assert.Near(new Vec3(c2.Back, c2.Height, 0f), r.Position, 1e-4f, "behind a standing player's facing");
        }

        [Test]
        public static void FirstPersonFromTheHead()
        {
            Vec3[] j = RetargetTests.KnownPose();   // heading 30° in the court frame
            var c = new FirstPersonCamera();
            CameraPose p = c.Update(j, 0f);
            Vec3 face = (j[Skeleton.Nose] - j[Skeleton.Neck]).Horizontal.Normalized;
            Assert.True(Vec3.AngleDeg(p.Forward.Horizontal, face) < 1f, "looks along the head: " + Vec3.AngleDeg(p.Forward.Horizontal, face));
            Assert.True(Vec3.Distance(p.Position, j[Skeleton.Nose]) < 0.15f, "eye at the head");
            Assert.True(p.Position.y >= j[Skeleton.Nose].y - 1e-4f, "not below the nose");
            // heading check against the court frame: the body faces heading ~30°, the head a bit more to the left
            float yaw = (float)(Math.Atan2(p.Forward.x, p.Forward.z) * 180.0 / Math.PI);
            Assert.True(Math.Abs(yaw - CourtFrame.HeadingToUnityYawDeg(30.0 * Math.PI / 180.0)) < 25f, "yaw near the body's: " + yaw);
            // turning the head: smoothed over frames
            var turned = (Vec3[])j.Clone();
            turned[Skeleton.Nose] = j[Skeleton.Neck] + Quat.AngleAxis(90f, Vec3.Up) * (j[Skeleton.Nose] - j[Skeleton.Neck]);
            CameraPose q = c.Update(turned, 1f / 90f);
            float step = Vec3.AngleDeg(q.Forward.Horizontal, p.Forward.Horizontal);
            Assert.True(step > 1f && step < 30f, "one frame turns part of the way: " + step);
            for (int i = 0; i < 90; i++) q = c.Update(turned, 1f / 90f);
            Vec3 face2 = (turned[Skeleton.Nose] - turned[Skeleton.Neck]).Horizontal.Normalized;
            Assert.True(Vec3.AngleDeg(q.Forward.Horizontal, face2) < 1f, "arrives after 1 s");
        }
    }
}
