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
        /// <param name="into">a frame to fill (recycled first; its states are reused), or null for a new one</param>
        public static PlayerFrame ToPlayerFrame(Frame frame, long captureUs, long sendUs, uint unitUm = 1000, PlayerFrame into = null)
        {
            float unit = (unitUm == 0 ? 1000u : unitUm) * 1e-6f;
            PlayerFrame f = into ?? new PlayerFrame();
            f.Recycle();
            f.FrameId = (long)frame.FrameId;
            f.CaptureUs = captureUs;
            f.SendUs = sendUs;
            for (int i = 0; i < frame.Players.Count; i++)
            {
                WirePlayer p = frame.Players[i];
                if (p.Status == TrackStatus.Left) continue;
                int px = p.PositionMm[0], py = p.PositionMm[1], pz = p.PositionMm[2];
                PlayerState s = f.RentState();
                s.Id = (int)p.PlayerId;
                s.Position = CourtFrame.ToUnity(px * unit, py * unit, pz * unit);
                s.HeadingRad = p.YawMrad * 0.001f;
                s.PoseState = p.PoseState;
                s.IdentityId = (int)p.IdentityId;
                if (p.VelocityMmS.Count == 3)
                {
                    s.Velocity = CourtFrame.ToUnity(p.VelocityMmS[0] * unit, p.VelocityMmS[1] * unit, p.VelocityMmS[2] * unit);
                    s.HasVelocity = true;
                }
                if (p.JointsMm.Count == 45)
                {
                    Vec3[] joints = s.PoseBuffer(15);
                    for (int j = 0; j < 15; j++)
                        joints[j] = CourtFrame.ToUnity((px + p.JointsMm[3 * j]) * unit, (py + p.JointsMm[3 * j + 1]) * unit,
                                                         (pz + p.JointsMm[3 * j + 2]) * unit);
                    float[] conf = s.ConfidenceBuffer(15);
                    bool has = p.JointConfidence != null && p.JointConfidence.Length == 15;
                    for (int j = 0; j < 15; j++) conf[j] = has ? p.JointConfidence[j] / 255f : 1f;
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
