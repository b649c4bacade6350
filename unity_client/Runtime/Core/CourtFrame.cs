// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>
    /// The one place where the court frame becomes Unity's frame (DESIGN.md).
    /// Court frame: origin at the centre of the playing surface on the floor, x along the long axis, y across,
    /// z up, metres, right-handed. Unity: left-handed, y up. <c>unity = (x, z, y)</c> of the court frame; the swap
    /// is a reflection, so the handedness changes and left stays left.
    /// </summary>
    public static class CourtFrame
    {
        /// <summary>Court point or direction (metres) to Unity.</summary>
        public static Vec3 ToUnity(double x, double y, double z) { return new Vec3((float)x, (float)z, (float)y); }

        /// <summary>Court millimetres (the wire's fixed point) to a Unity point in metres.</summary>
        public static Vec3 MillimetresToUnity(int xMm, int yMm, int zMm)
        {
            return new Vec3(xMm * 0.001f, zMm * 0.001f, yMm * 0.001f);
        }

        /// <summary>Unity point or direction back to court (x, y, z).</summary>
        public static void ToCourt(Vec3 u, out double x, out double y, out double z) { x = u.x; y = u.z; z = u.y; }

        /// <summary>
        /// A court heading (radians, counter-clockwise from +x seen from above, +z) to Unity's yaw in degrees
        /// (clockwise about +Y seen from above, 0 = facing +Z): yaw = 90° - heading.
        /// </summary>
        public static float HeadingToUnityYawDeg(double headingRad)
        {
            double yaw = 90.0 - headingRad * 180.0 / Math.PI;
            yaw %= 360.0;
            if (yaw < 0) yaw += 360.0;
            return (float)yaw;
        }

        /// <summary>The unit facing direction in Unity for a court heading (radians).</summary>
        public static Vec3 HeadingToUnityDirection(double headingRad)
        {
            return new Vec3((float)Math.Cos(headingRad), 0f, (float)Math.Sin(headingRad));
        }
    }
}
