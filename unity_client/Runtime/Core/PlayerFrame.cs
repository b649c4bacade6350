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
        /// <summary>What the pose rests on (schema v3; Unspecified: joints present = estimated, absent = no pose).</summary>
        public Wire.PoseState PoseState;
        /// <summary>The player identity of this track (schema v4; 0 = not identified): stats and roster entries of an
        /// identified stream are keyed by it.</summary>
        public int IdentityId;

        // buffers kept across reuse: Joints / Confidence point at them (or are null)
        private Vec3[] _jointStore;
        private float[] _confidenceStore;

        public PlayerState Clone()
        {
            var c = new PlayerState();
            c.CopyFrom(this);
            return c;
        }

        /// <summary>Become a copy of <paramref name="s"/> (into this object's own buffers: no allocation once they exist).</summary>
        public void CopyFrom(PlayerState s)
        {
            Id = s.Id; Position = s.Position; Velocity = s.Velocity; HasVelocity = s.HasVelocity;
            HeadingRad = s.HeadingRad; PoseState = s.PoseState; IdentityId = s.IdentityId;
            if (s.Joints == null) Joints = null;
            else System.Array.Copy(s.Joints, PoseBuffer(s.Joints.Length), s.Joints.Length);
            if (s.Confidence == null) Confidence = null;
            else System.Array.Copy(s.Confidence, ConfidenceBuffer(s.Confidence.Length), s.Confidence.Length);
        }

        /// <summary>Point <see cref="Joints"/> at this state's own buffer of <paramref name="n"/> joints and return it.</summary>
        public Vec3[] PoseBuffer(int n)
        {
            if (_jointStore == null || _jointStore.Length != n) _jointStore = new Vec3[n];
            Joints = _jointStore;
            return Joints;
        }

        /// <summary>Point <see cref="Confidence"/> at this state's own buffer of <paramref name="n"/> values and return it.</summary>
        public float[] ConfidenceBuffer(int n)
        {
            if (_confidenceStore == null || _confidenceStore.Length != n) _confidenceStore = new float[n];
            Confidence = _confidenceStore;
            return Confidence;
        }

        /// <summary>Every field back to its default (buffers kept).</summary>
        public void Reset()
        {
            Id = 0; Position = Vec3.Zero; Velocity = Vec3.Zero; HasVelocity = false; HeadingRad = 0f;
            Joints = null; Confidence = null; PoseState = Wire.PoseState.Unspecified; IdentityId = 0;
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
        private readonly List<PlayerState> _spare = new List<PlayerState>();

        /// <summary>Empty the frame for reuse (its player states are kept for <see cref="RentState"/>).</summary>
        public void Recycle()
        {
            foreach (KeyValuePair<int, PlayerState> kv in Players) _spare.Add(kv.Value);
            Players.Clear();
            FrameId = 0; CaptureUs = 0; SendUs = 0;
        }

        /// <summary>A deep copy (for a caller that keeps a frame it also gives to a <see cref="JitterBuffer"/>).</summary>
        public PlayerFrame Clone()
        {
            var c = new PlayerFrame { FrameId = FrameId, CaptureUs = CaptureUs, SendUs = SendUs };
            foreach (KeyValuePair<int, PlayerState> kv in Players) c.Players[kv.Key] = kv.Value.Clone();
            return c;
        }

        /// <summary>A cleared state owned by this frame (reused when one is spare); add it to <see cref="Players"/>.</summary>
        public PlayerState RentState()
        {
            if (_spare.Count == 0) return new PlayerState();
            PlayerState s = _spare[_spare.Count - 1];
            _spare.RemoveAt(_spare.Count - 1);
            s.Reset();
            return s;
        }
    }
}
