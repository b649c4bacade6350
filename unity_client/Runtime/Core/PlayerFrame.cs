// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System.Collections.Generic;

namespace Courtside.Core
{
    /// <summary>One player's state in one frame, already in Unity's frame (metres).</summary>
    public sealed class PlayerState
    {
        /// <summary>Track / player id (stable across frames).</summary>
        public int Id;
        /// <summary>Ground position of the player's centre (y is the floor height).</summary>
        public Vec3 Position;
        /// <summary>Velocity in m/s; meaningful only when <see cref="HasVelocity"/>.</summary>
        public Vec3 Velocity;
        public bool HasVelocity;
        /// <summary>Facing direction as a court heading in radians (counter-clockwise from court +x).</summary>
        public float HeadingRad;
        /// <summary>15 joints (body-15 order) in Unity's frame, or null when the frame carries no pose.</summary>
        public Vec3[] Joints;
        /// <summary>Per-joint confidence in [0, 1], or null.</summary>
        public float[] Confidence;

        public PlayerState Clone()
        {
            var c = (PlayerState)MemberwiseClone();
            if (Joints != null) c.Joints = (Vec3[])Joints.Clone();
            if (Confidence != null) c.Confidence = (float[])Confidence.Clone();
            return c;
        }
    }

    /// <summary>A full-state frame: every player known at one capture time.</summary>
    public sealed class PlayerFrame
    {
        /// <summary>Monotonic frame id from the server.</summary>
        public long FrameId;
        /// <summary>Capture time, Unix epoch microseconds (server clock).</summary>
        public long CaptureUs;
        /// <summary>Server send time, Unix epoch microseconds (server clock); 0 when unknown.</summary>
        public long SendUs;
        public readonly Dictionary<int, PlayerState> Players = new Dictionary<int, PlayerState>();
    }
}
