// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>
    /// A unit quaternion (x, y, z, w) with UnityEngine.Quaternion's semantics: <c>a * b</c> applies b first,
    /// <see cref="LookRotation"/> maps +Z to the forward direction and +Y toward the up hint.
    /// </summary>
    public struct Quat
    {
        public float x;
        public float y;
        public float z;
        public float w;

        public Quat(float x, float y, float z, float w) { this.x = x; this.y = y; this.z = z; this.w = w; }

        public static readonly Quat Identity = new Quat(0f, 0f, 0f, 1f);

        public static Quat operator *(Quat a, Quat b)
        {
            return new Quat(
                a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                a.w * b.y + a.y * b.w + a.z * b.x - a.x * b.z,
                a.w * b.z + a.z * b.w + a.x * b.y - a.y * b.x,
                a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z);
        }

        /// <summary>Rotate a vector: q v q^-1.</summary>
        public static Vec3 operator *(Quat q, Vec3 v)
        {
            // t = 2 * cross(q.xyz, v); v' = v + w t + cross(q.xyz, t)
            var u = new Vec3(q.x, q.y, q.z);
            Vec3 t = Vec3.Cross(u, v) * 2f;
            return v + t * q.w + Vec3.Cross(u, t);
        }

        /// <summary>The inverse of a unit quaternion (its conjugate).</summary>
        public Quat Inverse { get { return new Quat(-x, -y, -z, w); } }

        public Quat Normalized
        {
            get
            {
                float m = (float)Math.Sqrt(x * x + y * y + z * z + w * w);
                return m > 1e-9f ? new Quat(x / m, y / m, z / m, w / m) : Identity;
            }
        }

        public static float Dot(Quat a, Quat b) { return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w; }

        /// <summary>Rotation of <paramref name="angleDeg"/> degrees about <paramref name="axis"/>.</summary>
        public static Quat AngleAxis(float angleDeg, Vec3 axis)
        {
            Vec3 n = axis.Normalized;
            double h = angleDeg * Math.PI / 360.0;
            float s = (float)Math.Sin(h);
            return new Quat(n.x * s, n.y * s, n.z * s, (float)Math.Cos(h));
        }

        /// <summary>Unity's Euler order: rotate about Z, then X, then Y (degrees).</summary>
        public static Quat Euler(float pitchDeg, float yawDeg, float rollDeg)
        {
            return AngleAxis(yawDeg, Vec3.Up) * AngleAxis(pitchDeg, Vec3.Right) * AngleAxis(rollDeg, Vec3.Forward);
        }

        /// <summary>
        /// The rotation whose +Z axis points along <paramref name="forward"/> and whose +Y axis lies in the plane of
        /// forward and <paramref name="up"/>. When up is (nearly) parallel to forward another up is chosen, so
        /// the result is always a valid rotation. A zero forward gives the identity.
        /// </summary>
        public static Quat LookRotation(Vec3 forward, Vec3 up)
        {
            Vec3 f = forward.Normalized;
            if (f.SqrMagnitude < 0.5f) return Identity;
            Vec3 r = Vec3.Cross(up, f);
            if (r.SqrMagnitude < 1e-8f)
            {
                // up parallel to forward: pick the world axis least aligned with forward.
                Vec3 alt = Math.Abs(f.y) < 0.9f ? Vec3.Up : Vec3.Forward;
                r = Vec3.Cross(alt, f);
            }
            r = r.Normalized;
            Vec3 u = Vec3.Cross(f, r);
            return FromBasis(r, u, f);
        }

        public static Quat LookRotation(Vec3 forward) { return LookRotation(forward, Vec3.Up); }

        /// <summary>Quaternion of the rotation matrix with columns (right, up, forward) (orthonormal).</summary>
        public static Quat FromBasis(Vec3 r, Vec3 u, Vec3 f)
        {
            float m00 = r.x, m01 = u.x, m02 = f.x;
            float m10 = r.y, m11 = u.y, m12 = f.y;
            float m20 = r.z, m21 = u.z, m22 = f.z;
            float trace = m00 + m11 + m22;
            Quat q;
            if (trace > 0f)
            {
                float s = (float)Math.Sqrt(trace + 1f) * 2f;
                q = new Quat((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25f * s);
            }
            else if (m00 > m11 && m00 > m22)
            {
                float s = (float)Math.Sqrt(1f + m00 - m11 - m22) * 2f;
                q = new Quat(0.25f * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s);
            }
            else if (m11 > m22)
            {
                float s = (float)Math.Sqrt(1f + m11 - m00 - m22) * 2f;
                q = new Quat((m01 + m10) / s, 0.25f * s, (m12 + m21) / s, (m02 - m20) / s);
            }
            else
            {
                float s = (float)Math.Sqrt(1f + m22 - m00 - m11) * 2f;
                q = new Quat((m02 + m20) / s, (m12 + m21) / s, 0.25f * s, (m10 - m01) / s);
            }
            return q.Normalized;
        }

        /// <summary>Spherical interpolation along the shorter arc; t is clamped to [0, 1].</summary>
        public static Quat Slerp(Quat a, Quat b, float t)
        {
            t = Math.Max(0f, Math.Min(1f, t));
            float d = Dot(a, b);
            if (d < 0f) { b = new Quat(-b.x, -b.y, -b.z, -b.w); d = -d; }
            if (d > 0.9995f)
            {
                return new Quat(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t,
                                a.w + (b.w - a.w) * t).Normalized;
            }
            double th = Math.Acos(d);
            double sn = Math.Sin(th);
            float wa = (float)(Math.Sin((1 - t) * th) / sn);
            float wb = (float)(Math.Sin(t * th) / sn);
            return new Quat(a.x * wa + b.x * wb, a.y * wa + b.y * wb, a.z * wa + b.z * wb, a.w * wa + b.w * wb);
        }

        /// <summary>Angle between two rotations in degrees.</summary>
        public static float AngleDeg(Quat a, Quat b)
        {
            float d = Math.Min(1f, Math.Abs(Dot(a.Normalized, b.Normalized)));
            return (float)(2.0 * Math.Acos(d) * 180.0 / Math.PI);
        }

        public override string ToString() { return string.Format("({0:F4}, {1:F4}, {2:F4}, {3:F4})", x, y, z, w); }
    }
}
