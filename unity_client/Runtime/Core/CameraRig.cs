// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>A camera pose in Unity's frame.</summary>
    public struct CameraPose
    {
        public Vec3 Position;
        public Quat Rotation;
        public CameraPose(Vec3 p, Quat r) { Position = p; Rotation = r; }
        /// <summary>The viewing direction (+Z of the rotation).</summary>
        public Vec3 Forward { get { return Rotation * Vec3.Forward; } }
    }

    /// <summary>The viewing modes.</summary>
    public enum CameraMode { Orbit = 0, Free = 1, Follow = 2, FirstPerson = 3 }

    /// <summary>Orbit around a target (the court centre by default): yaw and pitch in degrees, distance in metres.
    /// Position = target + Euler(pitch, yaw) * (0, 0, -distance); the camera looks at the target.</summary>
    public sealed class OrbitCamera
    {
        public Vec3 Target = new Vec3(0f, 0f, 0f);
        public float YawDeg;
        public float PitchDeg = 35f;
        public float Distance = 25f;
        public float MinPitchDeg = 2f, MaxPitchDeg = 89f, MinDistance = 2f, MaxDistance = 120f;

        /// <summary>Apply input: degrees of yaw and pitch, and a zoom factor (&lt; 1 closer).</summary>
        public void Rotate(float dYawDeg, float dPitchDeg, float zoom = 1f)
        {
            YawDeg = (YawDeg + dYawDeg) % 360f;
            PitchDeg = Math.Max(MinPitchDeg, Math.Min(MaxPitchDeg, PitchDeg + dPitchDeg));
            if (zoom > 0) Distance = Math.Max(MinDistance, Math.Min(MaxDistance, Distance * zoom));
        }

        public CameraPose Pose()
        {
            Quat r = Quat.Euler(PitchDeg, YawDeg, 0f);
            return new CameraPose(Target + r * new Vec3(0f, 0f, -Distance), r);
        }
    }

    /// <summary>Free flight: any position and direction. Moves are in the camera's own axes (x right, y up, z forward).</summary>
    public sealed class FreeCamera
    {
        public Vec3 Position = new Vec3(0f, 1.7f, -10f);
        public float YawDeg;
        public float PitchDeg;
        public float MinHeight = 0.1f;

        public void Look(float dYawDeg, float dPitchDeg)
        {
            YawDeg = (YawDeg + dYawDeg) % 360f;
            PitchDeg = Math.Max(-89f, Math.Min(89f, PitchDeg + dPitchDeg));
        }

        /// <summary>Move by a local offset (metres) in the camera's axes; the height stays above <see cref="MinHeight"/>.</summary>
        public void Move(Vec3 local)
        {
            Position = Position + Quat.Euler(PitchDeg, YawDeg, 0f) * local;
            if (Position.y < MinHeight) Position.y = MinHeight;
        }

        public CameraPose Pose() { return new CameraPose(Position, Quat.Euler(PitchDeg, YawDeg, 0f)); }
    }

    /// <summary>
    /// Follow a player from behind and above. The heading is the player's velocity direction when faster than
    /// <see cref="MinSpeed"/>, else the player's facing, smoothed exponentially with time constant
    /// <see cref="SmoothTime"/> (<c>h += (goal - h) (1 - exp(-dt / tau))</c>); the camera sits at
    /// <c>p - heading * Back + up * Height</c> and looks at <c>p + heading * LookAhead + up * LookHeight</c>.
    /// </summary>
    public sealed class FollowCamera
    {
        public float Back = 4.5f, Height = 2.5f, LookAhead = 3f, LookHeight = 1.2f, SmoothTime = 0.35f, MinSpeed = 0.5f;
        private bool _has;
        private Vec3 _pos;
        private Vec3 _heading = Vec3.Forward;

        /// <summary>Forget the smoothing state (jump straight to the next goal).</summary>
        public void Reset() { _has = false; }

        /// <param name="player">the player's ground position (Unity)</param>
        /// <param name="velocity">the player's velocity (Unity, m/s)</param>
        /// <param name="facing">the player's facing direction (Unity, horizontal), used when slow</param>
        /// <param name="dtS">seconds since the last update</param>
        public CameraPose Update(Vec3 player, Vec3 velocity, Vec3 facing, float dtS)
        {
            Vec3 hv = velocity.Horizontal;
            Vec3 want = hv.Magnitude > MinSpeed ? hv.Normalized : facing.Horizontal.Normalized;
            if (want.SqrMagnitude < 0.5f) want = _heading;
            float a = _has ? (float)(1.0 - Math.Exp(-Math.Max(0f, dtS) / SmoothTime)) : 1f;
            _heading = Vec3.Lerp(_heading, want, a).Normalized;
            if (_heading.SqrMagnitude < 0.5f) _heading = want;
            // the offset swings with the smoothed heading; the translation follows the player rigidly (a smoothed
            // position would trail a 7 m/s sprinter by v * SmoothTime).
            _pos = player - _heading * Back + Vec3.Up * Height;
            _has = true;
            Vec3 look = player + _heading * LookAhead + Vec3.Up * LookHeight;
            return new CameraPose(_pos, Quat.LookRotation(look - _pos, Vec3.Up));
        }
    }

    /// <summary>
    /// First person from a player's head: the eye sits <see cref="EyeForward"/> m in front of the neck-nose midpoint,
    /// looking along the head's horizontal direction (neck to nose) pitched by the nose's height above the neck
    /// minus its neutral value; rotation smoothed with time constant <see cref="SmoothTime"/>.
    /// </summary>
    public sealed class FirstPersonCamera
    {
        public float EyeForward = 0.08f, SmoothTime = 0.12f, NeutralNoseRiseM = 0.12f;
        private bool _has;
        private Quat _rot = Quat.Identity;

        public void Reset() { _has = false; }

        /// <param name="joints">the player's 15 joints (Unity)</param>
        /// <param name="dtS">seconds since the last update</param>
        public CameraPose Update(Vec3[] joints, float dtS)
        {
            Vec3 neck = joints[Skeleton.Neck], nose = joints[Skeleton.Nose];
            Vec3 head = nose - neck;
            Vec3 fwd = head.Horizontal.Normalized;
            if (fwd.SqrMagnitude < 0.5f)
            {
                Vec3 r, u, f;
                fwd = Retargeter.BodyFrame(joints, out r, out u, out f) ? f.Horizontal.Normalized : Vec3.Forward;
            }
            float pitch = (float)(-Math.Atan2(head.y - NeutralNoseRiseM, Math.Max(0.05f, head.Horizontal.Magnitude)) * 180.0 / Math.PI);
            pitch = Math.Max(-60f, Math.Min(60f, pitch));
            Quat yawRot = Quat.LookRotation(fwd, Vec3.Up);
            Quat goal = yawRot * Quat.AngleAxis(pitch, Vec3.Right);
            float a = _has ? (float)(1.0 - Math.Exp(-Math.Max(0f, dtS) / SmoothTime)) : 1f;
            _rot = Quat.Slerp(_rot, goal, a);
            _has = true;
            Vec3 eye = Vec3.Lerp(neck, nose, 0.5f) + fwd * EyeForward;
            eye.y = Math.Max(eye.y, nose.y);
            return new CameraPose(eye, _rot);
        }
    }
}
