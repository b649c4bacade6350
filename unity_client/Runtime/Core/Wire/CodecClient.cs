// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core.Wire
{
    /// <summary>The client's own messages (Ping, Subscribe, Seek), each wrapped in an Envelope.</summary>
    public static partial class Codec
    {
        // ------------------------------------------------------------------------------------------
        // client -> server
        // ------------------------------------------------------------------------------------------

        private static byte[] Wrap(int payloadField, WireWriter payload, ulong sequence, long sendTimeUs)
        {
            var w = new WireWriter();
            w.UInt32(1, SchemaVersion);
            w.UInt64(2, sequence);
            w.Int64(4, sendTimeUs);
            w.Message(payloadField, payload);
            return w.ToArray();
        }

        /// <summary>An Envelope with a Ping (client clock µs and a nonce the Pong echoes).</summary>
        public static byte[] EncodePing(long clientTimeUs, ulong nonce, ulong sequence)
        {
            var p = new WireWriter();
            p.Int64(1, clientTimeUs);
            p.UInt64(2, nonce);
            return Wrap(21, p, sequence, clientTimeUs);
        }

        /// <summary>An Envelope with a Subscribe (empty lists = everything).</summary>
        public static byte[] EncodeSubscribe(Subscribe s, ulong sequence, long sendTimeUs)
        {
            if (s == null) throw new ArgumentNullException("s");
            var p = new WireWriter();
            p.PackedInt32(1, s.Channels);
            p.PackedUInt32(2, s.PlayerIds);
            p.Float(3, s.MaxRateHz);
            p.String(4, s.Token);
            p.Bool(5, s.JointsOff);
            return Wrap(20, p, sequence, sendTimeUs);
        }

        /// <summary>An Envelope with a Seek (replays only).</summary>
        public static byte[] EncodeSeek(Seek s, ulong sequence, long sendTimeUs)
        {
            if (s == null) throw new ArgumentNullException("s");
            if (s.Speed < 0) throw new ArgumentException("seek.speed must not be negative", "s");
            var p = new WireWriter();
            p.Int64(1, s.TimeUs);
            p.Int64(2, s.RelativeUs);
            p.Float(3, s.Speed);
            p.Bool(4, s.Pause);
            p.Bool(5, s.Resume);
            p.String(6, s.Token);
            return Wrap(22, p, sequence, sendTimeUs);
        }
    }
}
