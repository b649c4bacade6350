// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using Courtside.Core.Wire;

namespace Courtside.Core
{
    /// <summary>
    /// The pose a viewer shows for one player, honest about the pose state (schema v3, proto PoseState):
    /// Estimated / PointsOnly / ImagesOnly (or Unspecified with joints) are shown as sent and remembered (relative to the
    /// player's position); NotEstimated shows the last good pose moved with the player, faded, for at most
    /// <see cref="HoldSeconds"/>, never an invented one; Implausible shows the joints as sent, faded, and is not
    /// remembered; Unspecified without joints is no pose (the body is drawn as one capsule).
    /// </summary>
    public sealed class PoseHold
    {
        /// <summary>Opacity of a held (not estimated) or implausible pose.</summary>
        public float FadedAlpha = 0.35f;
        /// <summary>Longest time a last good pose stands in for a not-estimated one (s).</summary>
        public float HoldSeconds = 5f;
        private readonly Vec3[] _relative = new Vec3[Skeleton.Count];
        private bool _has;
        private float _age;

        /// <summary>True while a last good pose is remembered.</summary>
        public bool HasPose { get { return _has; } }

        public void Reset() { _has = false; _age = 0f; }

        /// <summary>
        /// Resolve this frame's pose in place: for a held pose <paramref name="s"/>'s joints are set from the memory
        /// (into its own buffer). Returns the opacity to draw the pose with: 1 = as estimated, <see cref="FadedAlpha"/>
        /// = held or implausible, 0 = no pose (joints null).
        /// </summary>
        public float Apply(PlayerState s, float dtS)
        {
            bool joints = s.Joints != null && s.Joints.Length == Skeleton.Count;
            switch (s.PoseState)
            {
                case PoseState.Implausible:
                    return joints ? FadedAlpha : Held(s, dtS);
                case PoseState.NotEstimated:
                    return Held(s, dtS);
                default:
                    if (!joints)
                    {
                        s.Joints = null;
                        return 0f;
                    }
                    for (int j = 0; j < Skeleton.Count; j++) _relative[j] = s.Joints[j] - s.Position;
                    _has = true;
                    _age = 0f;
                    return 1f;
            }
        }

        private float Held(PlayerState s, float dtS)
        {
            _age += dtS > 0 ? dtS : 0f;
            if (!_has || _age > HoldSeconds)
            {
                s.Joints = null;
                return 0f;
            }
            Vec3[] j = s.PoseBuffer(Skeleton.Count);
            for (int i = 0; i < Skeleton.Count; i++) j[i] = s.Position + _relative[i];
            return FadedAlpha;
        }
    }
}
