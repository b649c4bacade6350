// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>The Humanoid bones Courtside drives (names as UnityEngine.HumanBodyBones).</summary>
    public enum AvatarBone
    {
        Hips = 0, Spine, Neck, LeftUpperArm, LeftLowerArm, RightUpperArm, RightLowerArm,
        LeftUpperLeg, LeftLowerLeg, RightUpperLeg, RightLowerLeg,
    }

    /// <summary>
    /// Bone rotations of a Humanoid avatar from 15 joint positions (body-15, Unity frame), after the
    /// VNect / ThreeDPoseUnityBarracuda scheme. Once, from the bind pose: per bone
    /// <c>K = Inverse(LookRotation(d_bind, hint_bind)) * R_bind</c>, where d is the direction from the bone's joint
    /// to its child joint and hint an axis of the body that is never parallel to d. Each frame:
    /// <c>R = LookRotation(d, hint) * K</c>, so the bone's own axis toward its child lands on d exactly and its twist
    /// follows the hint (no flips). Hints: the body's right axis for spine, neck and legs; the body's forward axis for
    /// arms, blended toward up when an arm points forward. The hips take the body frame itself:
    /// right = (r_hip - l_hip) + (r_shoulder - l_shoulder), up = neck - mid_hip made orthogonal to right,
    /// forward = right x up (Unity's left-handed cross).
    /// </summary>
    public sealed class Retargeter
    {
        /// <summary>Number of bones in <see cref="AvatarBone"/>.</summary>
        public const int BoneCount = 11;

        // bone -> (from joint, to joint, hint: 0 = body right, 1 = body forward / up blend)
        private static readonly int[,] Map =
        {
            { Skeleton.MidHip, Skeleton.Neck, 0 },           // Hips (direction unused; the body frame is used)
            { Skeleton.MidHip, Skeleton.Neck, 0 },           // Spine
            { Skeleton.Neck, Skeleton.Nose, 0 },             // Neck
            { Skeleton.LShoulder, Skeleton.LElbow, 1 },      // LeftUpperArm
            { Skeleton.LElbow, Skeleton.LWrist, 1 },         // LeftLowerArm
            { Skeleton.RShoulder, Skeleton.RElbow, 1 },      // RightUpperArm
            { Skeleton.RElbow, Skeleton.RWrist, 1 },         // RightLowerArm
            { Skeleton.LHip, Skeleton.LKnee, 0 },            // LeftUpperLeg
            { Skeleton.LKnee, Skeleton.LAnkle, 0 },          // LeftLowerLeg
            { Skeleton.RHip, Skeleton.RKnee, 0 },            // RightUpperLeg
            { Skeleton.RKnee, Skeleton.RAnkle, 0 },          // RightLowerLeg
        };

        private readonly Quat[] _k = new Quat[BoneCount];
        private readonly OneEuroFilter[] _filters;
        private readonly Vec3[] _filtered = new Vec3[Skeleton.Count];

        /// <summary>Joint (from, to) of a bone: its direction runs from the first to the second joint.</summary>
        public static void BoneJoints(AvatarBone bone, out int from, out int to)
        {
            from = Map[(int)bone, 0];
            to = Map[(int)bone, 1];
        }

        /// <summary>Height of the avatar's bind pose (m), from <see cref="EstimateHeight"/>.</summary>
        public readonly float BindHeightM;

        /// <summary>
        /// Store the bind pose.
        /// </summary>
        /// <param name="bindJoints">the 15 joint positions of the avatar in its bind pose (Unity frame, world)</param>
        /// <param name="bindRotations">the world rotation of each <see cref="AvatarBone"/> in the bind pose</param>
        /// <param name="smoothing">optional One Euro settings (min cut-off Hz, beta) applied to the joints; null = none</param>
        /// <exception cref="ArgumentException">wrong array lengths, or a degenerate bind pose</exception>
        public Retargeter(Vec3[] bindJoints, Quat[] bindRotations, float[] smoothing = null)
        {
            if (bindJoints == null || bindJoints.Length != Skeleton.Count)
                throw new ArgumentException("bindJoints: expected " + Skeleton.Count + " joints", "bindJoints");
            if (bindRotations == null || bindRotations.Length != BoneCount)
                throw new ArgumentException("bindRotations: expected " + BoneCount + " rotations", "bindRotations");
            Vec3 right, up, fwd;
            if (!BodyFrame(bindJoints, out right, out up, out fwd))
                throw new ArgumentException("bindJoints: hips and shoulders give no body frame", "bindJoints");
            _k[0] = Quat.LookRotation(fwd, up).Inverse * bindRotations[0];
            for (int b = 1; b < BoneCount; b++)
            {
                Vec3 d = bindJoints[Map[b, 1]] - bindJoints[Map[b, 0]];
                if (d.SqrMagnitude < 1e-8f)
                    throw new ArgumentException("bindJoints: bone " + (AvatarBone)b + " has zero length", "bindJoints");
                _k[b] = Quat.LookRotation(d, Hint(Map[b, 2], d, right, up, fwd)).Inverse * bindRotations[b];
            }
            BindHeightM = EstimateHeight(bindJoints);
            if (smoothing != null)
            {
                _filters = new OneEuroFilter[Skeleton.Count];
                for (int j = 0; j < Skeleton.Count; j++) _filters[j] = new OneEuroFilter(smoothing[0], smoothing[1]);
            }
        }

        /// <summary>
        /// The body frame from the hip/shoulder triangle. Returns false when hips and shoulders coincide.
        /// </summary>
        public static bool BodyFrame(Vec3[] j, out Vec3 right, out Vec3 up, out Vec3 forward)
        {
            right = ((j[Skeleton.RHip] - j[Skeleton.LHip]) + (j[Skeleton.RShoulder] - j[Skeleton.LShoulder])).Normalized;
            Vec3 u = j[Skeleton.Neck] - j[Skeleton.MidHip];
            up = Vec3.ProjectOnPlane(u, right).Normalized;
            forward = Vec3.Cross(right, up);
            return right.SqrMagnitude > 0.5f && up.SqrMagnitude > 0.5f;
        }

        private static Vec3 Hint(int kind, Vec3 d, Vec3 right, Vec3 up, Vec3 fwd)
        {
            if (kind == 0) return right;
            // arms: forward, blended toward up as the arm turns toward forward (or backward).
            float c = Math.Abs(Vec3.Dot(d.Normalized, fwd));
            float k = c <= 0.45f ? 0f : c >= 0.97f ? 1f : (c - 0.45f) / 0.52f;
            k = k * k * (3 - 2 * k);
            return (fwd * (1 - k) + up * k).Normalized;
        }

        /// <summary>
        /// Solve one frame.
        /// </summary>
        /// <param name="joints">15 joints (Unity frame); not modified</param>
        /// <param name="rotations">out: world rotation per <see cref="AvatarBone"/> (length <see cref="BoneCount"/>)</param>
        /// <param name="dtS">seconds since the previous frame (for the One Euro filter; ignored without one)</param>
        /// <returns>false when the joints give no body frame (the rotations are then left as they were)</returns>
        public bool Solve(Vec3[] joints, Quat[] rotations, float dtS = 0f)
        {
            if (joints == null || joints.Length != Skeleton.Count) throw new ArgumentException("joints: expected 15", "joints");
            if (rotations == null || rotations.Length != BoneCount) throw new ArgumentException("rotations: expected 11", "rotations");
            Vec3[] j = joints;
            if (_filters != null)
            {
                j = _filtered;
                for (int i = 0; i < Skeleton.Count; i++) j[i] = _filters[i].Filter(joints[i], dtS);
            }
            Vec3 right, up, fwd;
            if (!BodyFrame(j, out right, out up, out fwd)) return false;
            rotations[0] = Quat.LookRotation(fwd, up) * _k[0];
            for (int b = 1; b < BoneCount; b++)
            {
                Vec3 d = j[Map[b, 1]] - j[Map[b, 0]];
                if (d.SqrMagnitude < 1e-8f) { rotations[b] = rotations[0] * _k[0].Inverse * _k[b]; continue; }
                rotations[b] = Quat.LookRotation(d, Hint(Map[b, 2], d, right, up, fwd)) * _k[b];
            }
            return true;
        }

        /// <summary>Avatar scale for a player of <paramref name="heightM"/> (profile), or from the joints when 0.</summary>
        public float ScaleFor(float heightM, Vec3[] joints = null)
        {
            float h = heightM > 0.5f ? heightM : (joints != null ? EstimateHeight(joints) : 0f);
            return h > 0.5f && BindHeightM > 0.5f ? h / BindHeightM : 1f;
        }

        /// <summary>
        /// Standing height (m) from joint positions: mean leg (hip-knee-ankle) + hip-to-neck + 1.6 x neck-to-nose
        /// (nose to crown) + 0.08 (ankle to sole). Rough (± 5 %), for players without a profile.
        /// </summary>
        public static float EstimateHeight(Vec3[] j)
        {
            float leg = 0.5f * ((j[Skeleton.LHip] - j[Skeleton.LKnee]).Magnitude + (j[Skeleton.LKnee] - j[Skeleton.LAnkle]).Magnitude
                              + (j[Skeleton.RHip] - j[Skeleton.RKnee]).Magnitude + (j[Skeleton.RKnee] - j[Skeleton.RAnkle]).Magnitude);
            float torso = (j[Skeleton.Neck] - j[Skeleton.MidHip]).Magnitude;
            float head = (j[Skeleton.Nose] - j[Skeleton.Neck]).Magnitude * 1.6f;
            return leg + torso + head + 0.08f;
        }
    }
}
