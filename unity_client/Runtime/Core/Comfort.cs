// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>The XR Origin's pose: floor position and yaw (degrees about +y). Pitch and roll never change.</summary>
    public struct RigPose
    {
        public Vec3 Position;
        public float YawDeg;
        public RigPose(Vec3 p, float yawDeg) { Position = p; YawDeg = yawDeg; }
    }

    /// <summary>
    /// The comfort rules of XR viewing, as pure functions and small state machines that a MonoBehaviour applies to
    /// the XR Origin. The head is tracked and never fought: the origin only moves in discrete steps (teleport, snap
    /// turn) computed once from where the head is at that instant, or glides at a bounded speed with a vignette.
    /// </summary>
    public static class Comfort
    {
        /// <summary>Rotate a horizontal offset by <paramref name="deg"/> about +y (Unity: clockwise seen from above).</summary>
        public static Vec3 Yaw(Vec3 v, float deg) { return Quat.AngleAxis(deg, Vec3.Up) * v; }

        /// <summary>
        /// The origin pose that puts the head (now at <paramref name="headWorld"/> with yaw <paramref name="headYawDeg"/>)
        /// above <paramref name="seat"/> facing <paramref name="seatYawDeg"/>, the floor at the seat's height: the origin
        /// turns about the head's vertical axis and moves horizontally; the head's height above the floor is kept.
        /// </summary>
        public static RigPose Teleport(RigPose origin, Vec3 headWorld, float headYawDeg, Vec3 seat, float seatYawDeg)
        {
            float turn = seatYawDeg - headYawDeg;
            Vec3 headInOrigin = headWorld - origin.Position;
            Vec3 turned = Yaw(headInOrigin, turn);
            var p = new Vec3(seat.x - turned.x, seat.y, seat.z - turned.z);
            return new RigPose(p, Normalize(origin.YawDeg + turn));
        }

        /// <summary>A snap turn of <paramref name="deg"/> about the head's vertical axis (the head stays where it is).</summary>
        public static RigPose SnapTurn(RigPose origin, Vec3 headWorld, float deg)
        {
            Vec3 rel = origin.Position - new Vec3(headWorld.x, origin.Position.y, headWorld.z);
            Vec3 p = new Vec3(headWorld.x, origin.Position.y, headWorld.z) + Yaw(rel, deg);
            return new RigPose(p, Normalize(origin.YawDeg + deg));
        }

        public static float Normalize(float deg)
        {
            deg %= 360f;
            return deg < 0 ? deg + 360f : deg;
        }
    }

    /// <summary>
    /// A teleport with a fade: the view fades to black over <see cref="FadeOutS"/>, the origin jumps once (while black),
    /// then fades back in over <see cref="FadeInS"/>. <see cref="Fade"/> is the black level in [0, 1].
    /// </summary>
    public sealed class FadeTeleport
    {
        public float FadeOutS = 0.15f, FadeInS = 0.2f;
        private int _phase;   // 0 idle, 1 fading out, 2 fading in
        private Vec3 _seat;
        private float _seatYaw;
        public float Fade { get; private set; }
        public bool Busy { get { return _phase != 0; } }

        /// <summary>Ask for a teleport to <paramref name="seat"/> facing <paramref name="yawDeg"/> (ignored while busy).</summary>
        public bool Request(Vec3 seat, float yawDeg)
        {
            if (_phase != 0) return false;
            _seat = seat;
            _seatYaw = yawDeg;
            _phase = 1;
            return true;
        }

        /// <summary>Advance by <paramref name="dtS"/>; returns true exactly once per teleport, at full black, with the
        /// new origin in <paramref name="origin"/> (computed from the head's pose at that instant).</summary>
        public bool Update(float dtS, ref RigPose origin, Vec3 headWorld, float headYawDeg)
        {
            if (_phase == 1)
            {
                Fade = FadeOutS > 0 ? Math.Min(1f, Fade + dtS / FadeOutS) : 1f;
                if (Fade < 1f) return false;
                origin = Comfort.Teleport(origin, headWorld, headYawDeg, _seat, _seatYaw);
                _phase = 2;
                return true;
            }
            if (_phase == 2)
            {
                Fade = FadeInS > 0 ? Math.Max(0f, Fade - dtS / FadeInS) : 0f;
                if (Fade <= 0f) _phase = 0;
            }
            return false;
        }
    }

    /// <summary>
    /// Follow a player as a seat that moves with them: the seat keeps a fixed world offset from the player (it never
    /// turns: only the user's head turns), the origin glides toward it at most <see cref="MaxSpeedMps"/> with at most
    /// <see cref="MaxAccelMps2"/>, stops inside <see cref="DeadbandM"/> (no creeping), and a gap wider than
    /// <see cref="TeleportBeyondM"/> is closed by a fade teleport instead of a fast glide. <see cref="Vignette"/> rises
    /// with the speed (0 at rest, 1 at full speed) so that peripheral motion is masked while moving.
    /// </summary>
    public sealed class FollowSeat
    {
        public float MaxSpeedMps = 1.5f, MaxAccelMps2 = 2f, DeadbandM = 0.75f, TeleportBeyondM = 6f, Gain = 1.2f;
        /// <summary>Seat position relative to the player (world axes): behind the near sideline by default.</summary>
        public Vec3 Offset = new Vec3(0f, 0f, -3f);
        private Vec3 _velocity;
        public float Speed { get { return _velocity.Magnitude; } }
        public float Vignette { get { return MaxSpeedMps > 0 ? Math.Min(1f, Speed / MaxSpeedMps) : 0f; } }

        public void Reset() { _velocity = Vec3.Zero; }

        /// <summary>Where the head should be for a player at <paramref name="player"/> (floor height of the player).</summary>
        public Vec3 SeatFor(Vec3 player) { return new Vec3(player.x + Offset.x, player.y, player.z + Offset.z); }

        /// <summary>
        /// Step toward the seat. Returns the horizontal translation to apply to the origin this frame; sets
        /// <paramref name="teleport"/> when the gap is too wide to glide (then translate nothing: fade-teleport to
        /// <see cref="SeatFor"/> instead).
        /// </summary>
        public Vec3 Step(Vec3 headWorld, Vec3 player, float dtS, out bool teleport)
        {
            Vec3 gap = (SeatFor(player) - headWorld).Horizontal;
            float d = gap.Magnitude;
            teleport = d > TeleportBeyondM;
            if (teleport || dtS <= 0f) { _velocity = Vec3.Zero; return Vec3.Zero; }
            Vec3 want = d > DeadbandM ? gap * Gain : Vec3.Zero;
            if (want.Magnitude > MaxSpeedMps) want = want.Normalized * MaxSpeedMps;
            Vec3 dv = want - _velocity;
            float maxDv = MaxAccelMps2 * dtS;
            if (dv.Magnitude > maxDv) dv = dv.Normalized * maxDv;
            _velocity = _velocity + dv;
            Vec3 step = _velocity * dtS;
            if (step.Magnitude > d) step = gap;   // never overshoot
            return step;
        }
    }

    /// <summary>Steps of AR tabletop placement (see <see cref="TabletopPlacement"/>).</summary>
    public enum PlacementState { Scanning = 0, Previewing = 1, Placed = 2 }

    /// <summary>
    /// The AR tabletop flow: Scanning (no horizontal surface hit yet) → Previewing (a ghost court follows the surface hit
    /// under the gaze / hand ray) → Placed (confirmed with a select; the app anchors the court there). While placed,
    /// two hands pinching scale (distance ratio) and rotate (angle of the line between the hands about +y) it;
    /// <see cref="FullSize"/> switches to the on-court mode at scale 1.
    /// </summary>
    public sealed class TabletopPlacement
    {
        public float MinScale = 0.01f, MaxScale = 1f, DefaultScale = 1f / 30f;
        /// <summary>A surface counts as a table when its normal is within this angle of up (degrees).</summary>
        public float MaxTiltDeg = 15f;
        public PlacementState State { get; private set; }
        public Vec3 Position { get; private set; }
        public float YawDeg { get; private set; }
        public float Scale { get; private set; }
        private bool _gesture;
        private float _startDist, _startScale, _startAngle, _startYaw;

        public TabletopPlacement() { Scale = DefaultScale; }

        /// <summary>A raycast result this frame (false = nothing hit). Only moves the preview before placement.</summary>
        public void OnHit(bool hit, Vec3 point, Vec3 normal, float viewerYawDeg)
        {
            if (State == PlacementState.Placed) return;
            bool table = hit && Vec3.AngleDeg(normal, Vec3.Up) <= MaxTiltDeg;
            State = table ? PlacementState.Previewing : PlacementState.Scanning;
            if (!table) return;
            Position = point;
            YawDeg = Comfort.Normalize(viewerYawDeg);   // the court's long axis across the viewer's line of sight
        }

        /// <summary>Confirm the preview (a select). False when there is no preview to confirm.</summary>
        public bool Confirm()
        {
            if (State != PlacementState.Previewing) return false;
            State = PlacementState.Placed;
            return true;
        }

        /// <summary>Back to scanning (a long press, or "move court").</summary>
        public void Reset() { State = PlacementState.Scanning; _gesture = false; Scale = DefaultScale; }

        /// <summary>The on-court mode: the court at full size with its centre at <paramref name="floorPoint"/>.</summary>
        public void FullSize(Vec3 floorPoint, float yawDeg)
        {
            Position = floorPoint;
            YawDeg = Comfort.Normalize(yawDeg);
            Scale = 1f;
            State = PlacementState.Placed;
        }

        private static float AngleDeg(Vec3 a, Vec3 b)
        {
            Vec3 d = (b - a).Horizontal;
            return (float)(Math.Atan2(d.x, d.z) * 180.0 / Math.PI);
        }

        /// <summary>Two hands pinching (both held) at <paramref name="left"/> and <paramref name="right"/>; call every
        /// frame while both are held, and <see cref="EndGesture"/> when one lets go.</summary>
        public void TwoHand(Vec3 left, Vec3 right)
        {
            if (State != PlacementState.Placed) return;
            float dist = (right - left).Horizontal.Magnitude;
            if (!_gesture)
            {
                if (dist < 0.02f) return;
                _gesture = true;
                _startDist = dist; _startScale = Scale; _startAngle = AngleDeg(left, right); _startYaw = YawDeg;
                return;
            }
            Scale = Math.Max(MinScale, Math.Min(MaxScale, _startScale * dist / _startDist));
            YawDeg = Comfort.Normalize(_startYaw + (AngleDeg(left, right) - _startAngle));
        }

        public void EndGesture() { _gesture = false; }
    }
}
