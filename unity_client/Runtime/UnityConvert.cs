// Courtside.Runtime: the only place Core's math types become UnityEngine's (both are Unity-frame already:
// the court -> Unity axis swap happened in Courtside.Core.CourtFrame).
using Courtside.Core;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>Conversions between Courtside.Core's Vec3/Quat and UnityEngine's Vector3/Quaternion.</summary>
    public static class UnityConvert
    {
        public static Vector3 ToUnity(this Vec3 v) { return new Vector3(v.x, v.y, v.z); }
        public static Quaternion ToUnity(this Quat q) { return new Quaternion(q.x, q.y, q.z, q.w); }
        public static Vec3 ToCore(this Vector3 v) { return new Vec3(v.x, v.y, v.z); }
        public static Quat ToCore(this Quaternion q) { return new Quat(q.x, q.y, q.z, q.w); }

        /// <summary>0xRRGGBB (roster colours) as a Color; <paramref name="fallback"/> when 0.</summary>
        public static Color Rgb(uint rgb, Color fallback)
        {
            if (rgb == 0) return fallback;
            return new Color(((rgb >> 16) & 0xFF) / 255f, ((rgb >> 8) & 0xFF) / 255f, (rgb & 0xFF) / 255f, 1f);
        }
    }
}
