// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>
    /// A 3-vector of floats in Unity's convention (left-handed, y up) unless a comment says otherwise.
    /// The formulas (dot, cross) are the same as UnityEngine.Vector3's, so values convert one to one.
    /// </summary>
    public struct Vec3 : IEquatable<Vec3>
    {
        public float x;
        public float y;
        public float z;

        public Vec3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }

        public static readonly Vec3 Zero = new Vec3(0f, 0f, 0f);
        public static readonly Vec3 One = new Vec3(1f, 1f, 1f);
        public static readonly Vec3 Up = new Vec3(0f, 1f, 0f);
        public static readonly Vec3 Right = new Vec3(1f, 0f, 0f);
        public static readonly Vec3 Forward = new Vec3(0f, 0f, 1f);

        public static Vec3 operator +(Vec3 a, Vec3 b) { return new Vec3(a.x + b.x, a.y + b.y, a.z + b.z); }
        public static Vec3 operator -(Vec3 a, Vec3 b) { return new Vec3(a.x - b.x, a.y - b.y, a.z - b.z); }
        public static Vec3 operator -(Vec3 a) { return new Vec3(-a.x, -a.y, -a.z); }
        public static Vec3 operator *(Vec3 a, float s) { return new Vec3(a.x * s, a.y * s, a.z * s); }
        public static Vec3 operator *(float s, Vec3 a) { return new Vec3(a.x * s, a.y * s, a.z * s); }
        public static Vec3 operator /(Vec3 a, float s) { return new Vec3(a.x / s, a.y / s, a.z / s); }

        public float SqrMagnitude { get { return x * x + y * y + z * z; } }
        public float Magnitude { get { return (float)Math.Sqrt(x * x + y * y + z * z); } }

        /// <summary>The unit vector along this one, or zero for a (near) zero vector.</summary>
        public Vec3 Normalized
        {
            get
            {
                float m = Magnitude;
                return m > 1e-9f ? this / m : Zero;
            }
        }

        /// <summary>This vector with y set to 0 (the horizontal part in Unity's frame).</summary>
        public Vec3 Horizontal { get { return new Vec3(x, 0f, z); } }

        public static float Dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

        public static Vec3 Cross(Vec3 a, Vec3 b)
        {
            return new Vec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
        }

        public static float Distance(Vec3 a, Vec3 b) { return (a - b).Magnitude; }

        public static Vec3 Lerp(Vec3 a, Vec3 b, float t) { return a + (b - a) * t; }

        /// <summary>Angle between two vectors in degrees (0 when either is zero).</summary>
        public static float AngleDeg(Vec3 a, Vec3 b)
        {
            float d = (float)Math.Sqrt(a.SqrMagnitude * b.SqrMagnitude);
            if (d < 1e-12f) return 0f;
            double c = Math.Max(-1.0, Math.Min(1.0, Dot(a, b) / d));
            return (float)(Math.Acos(c) * 180.0 / Math.PI);
        }

        /// <summary>The part of <paramref name="v"/> orthogonal to the unit vector <paramref name="n"/>.</summary>
        public static Vec3 ProjectOnPlane(Vec3 v, Vec3 n) { return v - n * Dot(v, n); }

        public bool Equals(Vec3 o) { return x == o.x && y == o.y && z == o.z; }
        public override bool Equals(object obj) { return obj is Vec3 && Equals((Vec3)obj); }
        public override int GetHashCode() { return x.GetHashCode() ^ (y.GetHashCode() << 2) ^ (z.GetHashCode() >> 2); }
        public override string ToString() { return string.Format("({0:F4}, {1:F4}, {2:F4})", x, y, z); }
    }
}
