// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System.Collections.Generic;

namespace Courtside.Core
{
    /// <summary>The shared 15-joint skeleton (Panoptic body-15 order, as perception/skeleton.py).</summary>
    public static class Skeleton
    {
        public const int Neck = 0;
        public const int Nose = 1;
        public const int MidHip = 2;
        public const int LShoulder = 3;
        public const int LElbow = 4;
        public const int LWrist = 5;
        public const int LHip = 6;
        public const int LKnee = 7;
        public const int LAnkle = 8;
        public const int RShoulder = 9;
        public const int RElbow = 10;
        public const int RWrist = 11;
        public const int RHip = 12;
        public const int RKnee = 13;
        public const int RAnkle = 14;
        public const int Count = 15;

        public static readonly string[] Names =
        {
            "neck", "nose", "mid_hip", "l_shoulder", "l_elbow", "l_wrist", "l_hip", "l_knee", "l_ankle",
            "r_shoulder", "r_elbow", "r_wrist", "r_hip", "r_knee", "r_ankle",
        };

        /// <summary>
        /// Null when the server's joint names (Hello.skeleton.joint_names) are body-15 in our order, else a sentence
        /// saying what differs (an empty list counts as body-15: older servers send none).
        /// </summary>
        public static string Mismatch(IList<string> jointNames)
        {
            if (jointNames == null || jointNames.Count == 0) return null;
            if (jointNames.Count != Count) return "expected " + Count + " joints, the server sends " + jointNames.Count;
            for (int i = 0; i < Count; i++)
                if (jointNames[i] != Names[i]) return "joint " + i + " is '" + jointNames[i] + "', expected '" + Names[i] + "'";
            return null;
        }

        /// <summary>(parent, child) joint pairs: a tree rooted at mid_hip (same as perception.skeleton.BONES).</summary>
        public static readonly int[,] Bones =
        {
            { MidHip, Neck }, { Neck, Nose }, { Neck, LShoulder }, { LShoulder, LElbow }, { LElbow, LWrist },
            { MidHip, LHip }, { LHip, LKnee }, { LKnee, LAnkle }, { Neck, RShoulder }, { RShoulder, RElbow },
            { RElbow, RWrist }, { MidHip, RHip }, { RHip, RKnee }, { RKnee, RAnkle },
        };
    }
}
