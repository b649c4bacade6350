// Courtside.Core: pure C# (7.x), no UnityEngine reference.
namespace Courtside.Core.Wire
{
    /// <summary>Wire messages (court frame, fixed point) to Core's Unity-frame types.</summary>
    public static class StreamConvert
    {
        /// <summary>
        /// A decoded Frame as a <see cref="PlayerFrame"/> in Unity metres (joints made absolute: the wire sends them
        /// relative to the player's position). Players with status Left are left out.
        /// </summary>
        /// <param name="frame">the decoded Frame</param>
        /// <param name="captureUs">Envelope.capture_time_us</param>
        /// <param name="sendUs">Envelope.send_time_us</param>
        /// <param name="unitUm">Hello.position_unit_um (0 = 1000, millimetres)</param>
        public static PlayerFrame ToPlayerFrame(Frame frame, long captureUs, long sendUs, uint unitUm = 1000)
        {
            float unit = (unitUm == 0 ? 1000u : unitUm) * 1e-6f;
            var f = new PlayerFrame { FrameId = (long)frame.FrameId, CaptureUs = captureUs, SendUs = sendUs };
            foreach (WirePlayer p in frame.Players)
            {
                if (p.Status == TrackStatus.Left) continue;
                int px = p.PositionMm[0], py = p.PositionMm[1], pz = p.PositionMm[2];
                var s = new PlayerState
                {
                    Id = (int)p.PlayerId,
                    Position = CourtFrame.ToUnity(px * unit, py * unit, pz * unit),
                    HeadingRad = p.YawMrad * 0.001f,
                };
                if (p.VelocityMmS.Count == 3)
                {
                    s.Velocity = CourtFrame.ToUnity(p.VelocityMmS[0] * unit, p.VelocityMmS[1] * unit, p.VelocityMmS[2] * unit);
                    s.HasVelocity = true;
                }
                if (p.JointsMm.Count == 45)
                {
                    s.Joints = new Vec3[15];
                    for (int j = 0; j < 15; j++)
                        s.Joints[j] = CourtFrame.ToUnity((px + p.JointsMm[3 * j]) * unit, (py + p.JointsMm[3 * j + 1]) * unit,
                                                         (pz + p.JointsMm[3 * j + 2]) * unit);
                    s.Confidence = new float[15];
                    bool has = p.JointConfidence != null && p.JointConfidence.Length == 15;
                    for (int j = 0; j < 15; j++) s.Confidence[j] = has ? p.JointConfidence[j] / 255f : 1f;
                }
                f.Players[s.Id] = s;
            }
            return f;
        }

        /// <summary>0xRRGGBB as (r, g, b) in [0, 1].</summary>
        public static void Rgb(uint rgb, out float r, out float g, out float b)
        {
            r = ((rgb >> 16) & 0xFF) / 255f;
            g = ((rgb >> 8) & 0xFF) / 255f;
            b = (rgb & 0xFF) / 255f;
        }
    }
}
