// Wire messages built in the tests (C#'s own writer), for streams longer than the golden files.
using System;
using System.Collections.Generic;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class TestStreams
    {
        public const long T0 = 1765500000000000;

        /// <summary>An Envelope with a Frame of <paramref name="players"/> posed players running in circles, at
        /// capture time T0 + k x 100 ms (send time 30 ms later). Player 5 is not estimated (no joints) on odd frames;
        /// player 6 is implausible.</summary>
        public static byte[] Frame(int k, int players)
        {
            long capture = T0 + k * 100000L;
            var f = new WireWriter();
            f.UInt64(1, (ulong)(1000 + k));
            Vec3[] pose = RetargetTests.KnownPose();
            for (int p = 0; p < players; p++)
            {
                double a = 0.4 * k * 0.1 + p;
                int x = (int)(Math.Cos(a) * (3000 + 200 * p)), y = (int)(Math.Sin(a) * (2000 + 100 * p));
                var w = new WireWriter();
                w.UInt32(1, (uint)(p + 1));
                w.Int32(2, (int)TrackStatus.Confirmed);
                w.PackedSInt32(3, new[] { x, y, 900 });
                w.PackedSInt32(4, new[] { (int)(-Math.Sin(a) * 1200), (int)(Math.Cos(a) * 800), 0 });
                w.PackedSInt32(6, new[] { 600, 500, 1800 });
                bool notEstimated = p == 4 && k % 2 == 1;
                if (!notEstimated)
                {
                    var joints = new int[45];
                    for (int j = 0; j < 15; j++)
                    {
                        // the pose's Unity (x, y, z) back to court (x, z, y), relative to its ground point
                        joints[3 * j] = (int)((pose[j].x - 3.0f) * 1000f);
                        joints[3 * j + 1] = (int)((pose[j].z + 2.0f) * 1000f);
                        joints[3 * j + 2] = (int)(pose[j].y * 1000f) - 900;
                    }
                    w.PackedSInt32(7, joints);
                    var conf = new byte[15];
                    for (int j = 0; j < 15; j++) conf[j] = (byte)(200 + j);
                    w.Bytes(8, conf);
                }
                w.Float(9, 0.9f);
                if (notEstimated) w.Int32(10, (int)PoseState.NotEstimated);
                else if (p == 5) w.Int32(10, (int)PoseState.Implausible);
                f.Message(2, w);
            }
            var e = new WireWriter();
            e.UInt32(1, 3);
            e.UInt64(2, (ulong)(k + 1));
            e.Int64(3, capture);
            e.Int64(4, capture + 30000);
            e.Message(12, f);
            return e.ToArray();
        }

        /// <summary>An Envelope with a Hello at <paramref name="rateHz"/> (nothing else set).</summary>
        public static byte[] Hello(float rateHz)
        {
            var h = new WireWriter();
            h.String(1, "courtside test stub");
            h.UInt32(2, 3);
            h.Float(8, rateHz);
            h.UInt32(12, 1000);
            var e = new WireWriter();
            e.UInt32(1, 3);
            e.UInt64(2, 1);
            e.Message(10, h);
            return e.ToArray();
        }

        /// <summary>An Envelope with a Stats of one player.</summary>
        public static byte[] Stats(int k)
        {
            var p = new WireWriter();
            p.UInt32(1, 1);
            p.Float(3, k);
            var s = new WireWriter();
            s.UInt64(1, (ulong)k);
            s.Message(2, p);
            var e = new WireWriter();
            e.UInt32(1, 3);
            e.Message(13, s);
            return e.ToArray();
        }
    }
}
