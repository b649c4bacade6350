// Retargeting a known pose: every bone's direction must match the joints within 2°.
using System;
using System.IO;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class RetargetTests
    {
        /// <summary>A T-pose avatar (Unity frame, facing +Z, 1.8 m): the 15 joint positions of its bones.</summary>
        public static Vec3[] TPose()
        {
            var j = new Vec3[15];
            j[Skeleton.MidHip] = new Vec3(0f, 1.0f, 0f);
            j[Skeleton.Neck] = new Vec3(0f, 1.5f, 0f);
            j[Skeleton.Nose] = new Vec3(0f, 1.62f, 0.1f);
            j[Skeleton.LShoulder] = new Vec3(-0.2f, 1.45f, 0f);
            j[Skeleton.LElbow] = new Vec3(-0.48f, 1.45f, 0f);
            j[Skeleton.LWrist] = new Vec3(-0.74f, 1.45f, 0f);
            j[Skeleton.RShoulder] = new Vec3(0.2f, 1.45f, 0f);
            j[Skeleton.RElbow] = new Vec3(0.48f, 1.45f, 0f);
            j[Skeleton.RWrist] = new Vec3(0.74f, 1.45f, 0f);
            j[Skeleton.LHip] = new Vec3(-0.1f, 0.95f, 0f);
            j[Skeleton.LKnee] = new Vec3(-0.1f, 0.52f, 0f);
            j[Skeleton.LAnkle] = new Vec3(-0.1f, 0.09f, 0f);
            j[Skeleton.RHip] = new Vec3(0.1f, 0.95f, 0f);
            j[Skeleton.RKnee] = new Vec3(0.1f, 0.52f, 0f);
            j[Skeleton.RAnkle] = new Vec3(0.1f, 0.09f, 0f);
            return j;
        }

        /// <summary>Arbitrary bind rotations, as a real rig has (bone axes are rarely the world's).</summary>
        public static Quat[] BindRotations(int seed)
        {
            var rng = new Random(seed);
            var q = new Quat[Retargeter.BoneCount];
            for (int b = 0; b < q.Length; b++)
                q[b] = Quat.Euler((float)rng.NextDouble() * 360f, (float)rng.NextDouble() * 360f, (float)rng.NextDouble() * 360f);
            return q;
        }

        /// <summary>A known pose in the court frame (facing heading 30°, mid-stride, left arm forward-up, right arm
        /// bent, head turned), converted to Unity.</summary>
        public static Vec3[] KnownPose()
        {
            double[,] court =
            {
                { 0.00, 0.00, 1.48 }, { 0.09, 0.03, 1.60 }, { 0.00, 0.00, 0.97 },
                { 0.00, 0.19, 1.43 }, { 0.26, 0.22, 1.50 }, { 0.50, 0.24, 1.62 },   // left arm forward and up
                { 0.00, 0.10, 0.95 }, { 0.22, 0.11, 0.58 }, { 0.15, 0.12, 0.12 },   // left leg forward, knee bent
                { 0.00, -0.19, 1.43 }, { -0.08, -0.24, 1.16 }, { 0.15, -0.27, 1.05 }, // right elbow bent 100°
                { 0.00, -0.10, 0.95 }, { -0.12, -0.11, 0.52 }, { -0.30, -0.12, 0.14 }, // right leg back
            };
            double h = 30.0 * Math.PI / 180.0, c = Math.Cos(h), s = Math.Sin(h);
            var j = new Vec3[15];
            for (int i = 0; i < 15; i++)
            {
                double x = court[i, 0], y = court[i, 1];
                j[i] = CourtFrame.ToUnity(3.0 + c * x - s * y, -2.0 + s * x + c * y, court[i, 2]);
            }
            return j;
        }

        private static void CheckBones(Vec3[] bind, Quat[] bindRot, Vec3[] pose, Quat[] rot, float tolDeg)
        {
            for (int b = 1; b < Retargeter.BoneCount; b++)
            {
                int from, to;
                Retargeter.BoneJoints((AvatarBone)b, out from, out to);
                // the bone's own (local) axis toward its child in the bind pose, carried by the solved rotation
                Vec3 local = bindRot[b].Inverse * (bind[to] - bind[from]);
                Vec3 got = rot[b] * local;
                float err = Vec3.AngleDeg(got, pose[to] - pose[from]);
                Assert.True(err < tolDeg, ((AvatarBone)b) + " off by " + err + "°");
            }
        }

        [Test]
        public static void KnownPoseBonesWithinTwoDegrees()
        {
            Vec3[] bind = TPose();
            Quat[] bindRot = BindRotations(3);
            var rt = new Retargeter(bind, bindRot);
            Vec3[] pose = KnownPose();
            var rot = new Quat[Retargeter.BoneCount];
            Assert.True(rt.Solve(pose, rot), "solved");
            CheckBones(bind, bindRot, pose, rot, 2f);
            // the hips face the body's forward (heading 30° in the court frame -> Unity yaw 60°)
            Vec3 hipsFwdLocal = bindRot[0].Inverse * Vec3.Forward;   // the T-pose faces +Z
            Vec3 fwd = rot[0] * hipsFwdLocal;
            float yaw = (float)(Math.Atan2(fwd.x, fwd.z) * 180.0 / Math.PI);
            Assert.Near(CourtFrame.HeadingToUnityYawDeg(30.0 * Math.PI / 180.0), yaw, 2.0, "hips yaw");
            // the bind pose itself solves to the bind rotations
            var same = new Quat[Retargeter.BoneCount];
            rt.Solve(bind, same);
            for (int b = 0; b < Retargeter.BoneCount; b++)
                Assert.True(Quat.AngleDeg(same[b], bindRot[b]) < 0.1f, "bind pose -> bind rotation " + (AvatarBone)b);
        }

        [Test]
        public static void BodyFrameOfTheTPose()
        {
            Vec3 right, up, fwd;
            Assert.True(Retargeter.BodyFrame(TPose(), out right, out up, out fwd), "frame");
            Assert.Near(Vec3.Right, right, 1e-5f, "right = +X (from left to right hip)");
            Assert.Near(Vec3.Up, up, 1e-5f, "up = +Y");
            Assert.Near(Vec3.Forward, fwd, 1e-5f, "forward = +Z (the way the nose points)");
            // the known pose faces court heading 30° = Unity direction (cos 30°, 0, sin 30°)
            Retargeter.BodyFrame(KnownPose(), out right, out up, out fwd);
            Assert.True(Vec3.AngleDeg(fwd.Horizontal, CourtFrame.HeadingToUnityDirection(Math.PI / 6)) < 3f, "faces heading 30°: " + fwd);
        }

        [Test]
        public static void PosesFromThePythonEncoderWithinTwoDegrees()
        {
            // the two posed players of golden/frame.bin (written by make_golden.py, rotated and noisy)
            Envelope e = Codec.DecodeEnvelope(File.ReadAllBytes(Path.Combine(TestRunner.GoldenDir, "frame.bin")));
            PlayerFrame f = StreamConvert.ToPlayerFrame(e.Frame, e.CaptureTimeUs, e.SendTimeUs);
            Vec3[] bind = TPose();
            Quat[] bindRot = BindRotations(7);
            var rt = new Retargeter(bind, bindRot);
            int n = 0;
            foreach (PlayerState p in f.Players.Values)
            {
                if (p.Joints == null) continue;
                var rot = new Quat[Retargeter.BoneCount];
                Assert.True(rt.Solve(p.Joints, rot), "solved player " + p.Id);
                CheckBones(bind, bindRot, p.Joints, rot, 2f);
                n++;
            }
            Assert.Equal(2, n, "posed players");
        }

        [Test]
        public static void ForwardKinematicsReproducesThePose()
        {
            // chain the solved rotations down a hierarchy (as Unity's transforms do) and compare joint directions
            Vec3[] bind = TPose();
            Quat[] bindRot = BindRotations(11);
            var rt = new Retargeter(bind, bindRot);
            Vec3[] pose = KnownPose();
            var rot = new Quat[Retargeter.BoneCount];
            rt.Solve(pose, rot);
            int[,] chains = { { 3, 4 }, { 5, 6 }, { 7, 8 }, { 9, 10 } }; // upper -> lower bones
            for (int c = 0; c < 4; c++)
            {
                int upper = chains[c, 0], lower = chains[c, 1], f0, t0, f1, t1;
                Retargeter.BoneJoints((AvatarBone)upper, out f0, out t0);
                Retargeter.BoneJoints((AvatarBone)lower, out f1, out t1);
                Vec3 p0 = pose[f0];
                Vec3 p1 = p0 + rot[upper] * (bindRot[upper].Inverse * (bind[t0] - bind[f0]));
                Vec3 p2 = p1 + rot[lower] * (bindRot[lower].Inverse * (bind[t1] - bind[f1]));
                float e1 = Vec3.AngleDeg(p1 - p0, pose[t0] - pose[f0]);
                float e2 = Vec3.AngleDeg(p2 - p1, pose[t1] - pose[f1]);
                Assert.True(e1 < 2f && e2 < 2f, "chain " + (AvatarBone)upper + ": " + e1 + "°, " + e2 + "°");
            }
        }

        [Test]
        public static void NoTwistFlipWhenTheArmPassesForward()
        {
            // raise the right arm from the side to straight ahead in 2° steps: the upper arm's rotation never jumps
            Vec3[] bind = TPose();
            var rt = new Retargeter(bind, BindRotations(5));
            Vec3[] pose = TPose();
            var rot = new Quat[Retargeter.BoneCount];
            Quat prev = Quat.Identity;
            for (int deg = 0; deg <= 90; deg += 2)
            {
                double a = deg * Math.PI / 180.0;
                var dir = new Vec3((float)Math.Cos(a), 0f, (float)Math.Sin(a));
                pose[Skeleton.RElbow] = pose[Skeleton.RShoulder] + dir * 0.28f;
                pose[Skeleton.RWrist] = pose[Skeleton.RShoulder] + dir * 0.54f;
                rt.Solve(pose, rot);
                Quat q = rot[(int)AvatarBone.RightUpperArm];
                if (deg > 0) Assert.True(Quat.AngleDeg(prev, q) < 12f, "upper arm jumps (a flip is ~180°) at " + deg + "°: " + Quat.AngleDeg(prev, q));
                prev = q;
            }
        }

        [Test]
        public static void ScaleFromProfileOrJoints()
        {
            var rt = new Retargeter(TPose(), BindRotations(1));
            Assert.Near(1.0, rt.BindHeightM / Retargeter.EstimateHeight(TPose()), 1e-6, "bind height");
            Assert.Near(2.06 / rt.BindHeightM, rt.ScaleFor(2.06f), 1e-5, "scale from the profile height");
            Assert.Near(1.0, rt.ScaleFor(0f, TPose()), 1e-5, "from the joints when no profile");
            Assert.True(Math.Abs(rt.BindHeightM - 1.8f) < 0.12f, "estimate near 1.8 m: " + rt.BindHeightM);
        }

        [Test]
        public static void SmoothingStillConverges()
        {
            Vec3[] bind = TPose();
            Quat[] bindRot = BindRotations(2);
            var rt = new Retargeter(bind, bindRot, new[] { 1.5f, 0.5f });
            Vec3[] pose = KnownPose();
            var rot = new Quat[Retargeter.BoneCount];
            rt.Solve(bind, rot, 1f / 60f);
            for (int i = 0; i < 120; i++) rt.Solve(pose, rot, 1f / 60f);
            CheckBones(bind, bindRot, pose, rot, 2f);
        }

        [Test]
        public static void BadInputIsRefused()
        {
            Assert.Throws<ArgumentException>(() => new Retargeter(new Vec3[3], BindRotations(1)), "3 joints");
            Assert.Throws<ArgumentException>(() => new Retargeter(new Vec3[15], BindRotations(1)), "degenerate bind pose");
            var rt = new Retargeter(TPose(), BindRotations(1));
            Assert.True(!rt.Solve(new Vec3[15], new Quat[Retargeter.BoneCount]), "all-zero joints: no body frame");
        }
    }
}
