// NOT UnityEngine: the value types of the stand-in (see UnityEngine.cs). Maths delegates to Courtside.Core.
using System;
using Courtside.Core;

namespace UnityEngine
{
    public struct Vector3
    {
        public float x, y, z;
        public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }
        public static Vector3 zero { get { return new Vector3(0, 0, 0); } }
        public static Vector3 one { get { return new Vector3(1, 1, 1); } }
        public static Vector3 up { get { return new Vector3(0, 1, 0); } }
        public static Vector3 down { get { return new Vector3(0, -1, 0); } }
        public static Vector3 right { get { return new Vector3(1, 0, 0); } }
        public static Vector3 forward { get { return new Vector3(0, 0, 1); } }
        internal Vec3 C { get { return new Vec3(x, y, z); } }
        internal static Vector3 U(Vec3 v) { return new Vector3(v.x, v.y, v.z); }
        public float magnitude { get { return C.Magnitude; } }
        public float sqrMagnitude { get { return C.SqrMagnitude; } }
        public Vector3 normalized { get { return U(C.Normalized); } }
        public static Vector3 operator +(Vector3 a, Vector3 b) { return new Vector3(a.x + b.x, a.y + b.y, a.z + b.z); }
        public static Vector3 operator -(Vector3 a, Vector3 b) { return new Vector3(a.x - b.x, a.y - b.y, a.z - b.z); }
        public static Vector3 operator -(Vector3 a) { return new Vector3(-a.x, -a.y, -a.z); }
        public static Vector3 operator *(Vector3 a, float s) { return new Vector3(a.x * s, a.y * s, a.z * s); }
        public static Vector3 operator *(float s, Vector3 a) { return a * s; }
        public static Vector3 operator /(Vector3 a, float s) { return new Vector3(a.x / s, a.y / s, a.z / s); }
        public static Vector3 Lerp(Vector3 a, Vector3 b, float t) { t = Mathf.Clamp01(t); return a + (b - a) * t; }
        public static float Angle(Vector3 a, Vector3 b) { return Vec3.AngleDeg(a.C, b.C); }
        public static float Distance(Vector3 a, Vector3 b) { return (a - b).magnitude; }
        public override string ToString() { return C.ToString(); }
    }

    public struct Vector2
    {
        public float x, y;
        public Vector2(float x, float y) { this.x = x; this.y = y; }
        public static Vector2 zero { get { return new Vector2(0, 0); } }
        public static Vector2 operator *(Vector2 a, float s) { return new Vector2(a.x * s, a.y * s); }
    }

    public struct Quaternion
    {
        public float x, y, z, w;
        public Quaternion(float x, float y, float z, float w) { this.x = x; this.y = y; this.z = z; this.w = w; }
        public static Quaternion identity { get { return new Quaternion(0, 0, 0, 1); } }
        internal Quat C { get { return new Quat(x, y, z, w); } }
        internal static Quaternion U(Quat q) { return new Quaternion(q.x, q.y, q.z, q.w); }
        public static Quaternion operator *(Quaternion a, Quaternion b) { return U(a.C * b.C); }
        public static Vector3 operator *(Quaternion q, Vector3 v) { return Vector3.U(q.C * v.C); }
        public static Quaternion Euler(float x, float y, float z) { return U(Quat.Euler(x, y, z)); }
        public static Quaternion AngleAxis(float deg, Vector3 axis) { return U(Quat.AngleAxis(deg, axis.C)); }
        public static Quaternion Inverse(Quaternion q) { return U(q.C.Normalized.Inverse); }
        public static Quaternion LookRotation(Vector3 f) { return U(Quat.LookRotation(f.C)); }
        public static Quaternion LookRotation(Vector3 f, Vector3 up) { return U(Quat.LookRotation(f.C, up.C)); }
        public static Quaternion FromToRotation(Vector3 a, Vector3 b)
        {
            Vec3 c = Vec3.Cross(a.C, b.C);
            float ang = Vec3.AngleDeg(a.C, b.C);
            if (c.SqrMagnitude < 1e-12f) return ang < 90f ? identity : AngleAxis(180f, Math.Abs(a.x) < 0.9f ? Vector3.right : Vector3.up);
            return U(Quat.AngleAxis(ang, c));
        }
        /// <summary>Unity's Z-X-Y Euler angles, in [0, 360).</summary>
        public Vector3 eulerAngles
        {
            get
            {
                Vec3 f = C * Vec3.Forward, r = C * Vec3.Right, u = C * Vec3.Up;
                double ex = Math.Asin(Math.Max(-1f, Math.Min(1f, -f.y))), ey = Math.Atan2(f.x, f.z), ez = Math.Atan2(r.y, u.y);
                return new Vector3(Deg(ex), Deg(ey), Deg(ez));
            }
        }
        private static float Deg(double rad) { float d = (float)(rad * 180.0 / Math.PI) % 360f; return d < 0 ? d + 360f : d; }
    }

    public struct Color
    {
        public float r, g, b, a;
        public Color(float r, float g, float b, float a = 1f) { this.r = r; this.g = g; this.b = b; this.a = a; }
        public static Color white { get { return new Color(1, 1, 1); } }
        public static Color black { get { return new Color(0, 0, 0); } }
        public static Color grey { get { return new Color(0.5f, 0.5f, 0.5f); } }
        public static Color clear { get { return new Color(0, 0, 0, 0); } }
        public static Color Lerp(Color x, Color y, float t)
        {
            t = Mathf.Clamp01(t);
            return new Color(x.r + (y.r - x.r) * t, x.g + (y.g - x.g) * t, x.b + (y.b - x.b) * t, x.a + (y.a - x.a) * t);
        }
    }

    public struct Rect { public Rect(float x, float y, float w, float h) { } }
    public struct Ray { public Vector3 origin, direction; public Ray(Vector3 o, Vector3 d) { origin = o; direction = d; } }
    public struct Pose { public Vector3 position; public Quaternion rotation; public Pose(Vector3 p, Quaternion r) { position = p; rotation = r; } }
}
