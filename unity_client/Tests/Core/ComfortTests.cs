// XR comfort rules (teleport, snap turn, follow seat) and the AR tabletop placement flow.
using System;

namespace Courtside.Core.Tests
{
    public static class ComfortTests
    {
        [Test]
        public static void TeleportPutsTheHeadOnTheSeatKeepingItsHeight()
        {
            var origin = new RigPose(new Vec3(1f, 0f, 1f), 30f);
            var head = new Vec3(1.4f, 1.65f, 0.7f);   // the tracked head, somewhere in the play space
            var seat = new Vec3(-10f, 0.5f, 8f);       // a stand seat, floor 0.5 m up
            RigPose o = Comfort.Teleport(origin, head, 80f, seat, 200f);
            // the head keeps its pose in the origin's space: its new world position = o.Position + yaw(turn) * (head - origin)
            Vec3 rel = Comfort.Yaw(head - origin.Position, o.YawDeg - origin.YawDeg);
            Vec3 after = o.Position + rel;
            Assert.Near(seat.x, after.x, 1e-4, "head above the seat (x)");
            Assert.Near(seat.z, after.z, 1e-4, "head above the seat (z)");
            Assert.Near(seat.y + 1.65f, after.y, 1e-4, "head height above the seat's floor kept");
            Assert.Near(Comfort.Normalize(30f + 120f), o.YawDeg, 1e-3, "the origin turned by seat yaw - head yaw");
        }

        [Test]
        public static void SnapTurnKeepsTheHeadInPlace()
        {
            var origin = new RigPose(new Vec3(2f, 0f, -1f), 10f);
            var head = new Vec3(2.5f, 1.6f, -0.4f);
            RigPose o = Comfort.SnapTurn(origin, head, 45f);
            Vec3 after = o.Position + Comfort.Yaw(head - origin.Position, 45f);
            Assert.Near(head, after, 1e-4f, "the head does not move in a snap turn");
            Assert.Near(55.0, o.YawDeg, 1e-4, "yaw + 45");
        }

        [Test]
        public static void FadeTeleportJumpsOnceAtFullBlack()
        {
            var t = new FadeTeleport();
            var origin = new RigPose(Vec3.Zero, 0f);
            Assert.True(t.Request(new Vec3(5f, 0f, 5f), 90f), "requested");
            Assert.True(!t.Request(new Vec3(9f, 0f, 9f), 0f), "a second request while busy is ignored");
            int jumps = 0;
            float maxFade = 0f;
            for (int i = 0; i < 100; i++)
            {
                RigPose before = origin;
                bool jumped = t.Update(0.011f, ref origin, new Vec3(0.2f, 1.6f, 0.1f), 0f);
                if (jumped) { jumps++; Assert.Near(1.0, t.Fade, 1e-6, "jump only at full black"); }
                else Assert.True(before.Position.Equals(origin.Position), "no motion outside the jump (frame " + i + ")");
                maxFade = Math.Max(maxFade, t.Fade);
            }
            Assert.Equal(1, jumps, "one discrete step");
            Assert.True(!t.Busy && t.Fade == 0f, "faded back in");
        }

        [Test]
        public static void FollowSeatGlidesAtBoundedSpeedAndNeverTurns()
        {
            var f = new FollowSeat();
            Vec3 head = new Vec3(0f, 1.6f, -3f);
            float maxSpeed = 0f, maxAccel = 0f, lastSpeed = 0f;
            const float dt = 1f / 90f;
            bool teleported = false;
            for (int i = 0; i < 900; i++)
            {
                // a sprinter at 7 m/s for 1 s, then jogging at 3 m/s
                float t = i * dt;
                var player = new Vec3(t < 1f ? 7f * t : 7f + 3f * (t - 1f), 0f, 0f);
                bool tp;
                Vec3 step = f.Step(head, player, dt, out tp);
                if (tp) { teleported = true; head = f.SeatFor(player) + new Vec3(0f, 1.6f, 0f); f.Reset(); lastSpeed = 0f; continue; }
                Assert.Near(0.0, step.y, 1e-9, "no vertical motion");
                head = head + step;
                float speed = step.Magnitude / dt;
                maxSpeed = Math.Max(maxSpeed, speed);
                maxAccel = Math.Max(maxAccel, Math.Abs(speed - lastSpeed) / dt);
                lastSpeed = speed;
            }
            Assert.True(maxSpeed <= f.MaxSpeedMps + 1e-3f, "speed bounded: " + maxSpeed);
            Assert.True(maxAccel <= f.MaxAccelMps2 + 0.05f, "acceleration bounded: " + maxAccel);
            Assert.True(teleported, "a gap wider than 6 m is closed by a teleport, not a fast glide");
            // at rest near the seat: no creeping
            var g = new FollowSeat();
            bool tp2;
            Vec3 s = g.Step(new Vec3(0.3f, 1.6f, -3f), Vec3.Zero, dt, out tp2);
            Assert.True(s.Magnitude == 0f && g.Vignette == 0f, "inside the dead band nothing moves and no vignette");
        }

        [Test]
        public static void TabletopPlacementFlow()
        {
            var p = new TabletopPlacement();
            Assert.Equal(PlacementState.Scanning, p.State, "starts scanning");
            Assert.True(!p.Confirm(), "nothing to confirm");
            p.OnHit(true, new Vec3(0f, 0.75f, 1f), new Vec3(0.7f, 0.7f, 0f), 0f);
            Assert.Equal(PlacementState.Scanning, p.State, "a wall / slope is not a table");
            p.OnHit(true, new Vec3(0.1f, 0.74f, 0.9f), new Vec3(0f, 1f, 0.05f), 20f);
            Assert.Equal(PlacementState.Previewing, p.State, "a table: preview");
            Assert.True(p.Confirm(), "confirmed");
            p.OnHit(true, new Vec3(5f, 0f, 5f), Vec3.Up, 0f);
            Assert.Near(new Vec3(0.1f, 0.74f, 0.9f), p.Position, 1e-6f, "placed: hits no longer move it");
            Assert.Near(1.0 / 30, p.Scale, 1e-6, "tabletop scale");
            // two hands: 0.2 m apart -> 0.4 m apart and turned 90 degrees
            p.TwoHand(new Vec3(-0.1f, 1f, 0.5f), new Vec3(0.1f, 1f, 0.5f));
            p.TwoHand(new Vec3(0f, 1f, 0.3f), new Vec3(0f, 1f, 0.7f));
            Assert.Near(2.0 / 30, p.Scale, 1e-5, "pinch apart doubles the scale");
            Assert.Near(Comfort.Normalize(20f - 90f), p.YawDeg, 1e-3, "turning the hands turns the court");
            p.TwoHand(new Vec3(-50f, 1f, 0f), new Vec3(50f, 1f, 0f));
            Assert.Near(p.MaxScale, p.Scale, 1e-6, "scale clamped");
            p.EndGesture();
            p.FullSize(Vec3.Zero, 0f);
            Assert.Equal(1f, p.Scale, "full size on-court mode");
        }
    }
}
