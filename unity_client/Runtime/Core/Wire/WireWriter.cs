// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;
using System.Collections.Generic;
using System.Text;

namespace Courtside.Core.Wire
{
    /// <summary>
    /// A minimal protocol-buffer writer for the client's own messages (Ping, Subscribe, Seek). Proto3 rules:
    /// fields at their default value (0, "", false) are not written; repeated scalars are packed.
    /// </summary>
    public sealed class WireWriter
    {
        private readonly List<byte> _b = new List<byte>(64);

        public byte[] ToArray() { return _b.ToArray(); }
        public int Length { get { return _b.Count; } }

        private void Raw(ulong v)
        {
            while (v >= 0x80) { _b.Add((byte)(v | 0x80)); v >>= 7; }
            _b.Add((byte)v);
        }

        private void Tag(int field, WireType t) { Raw(((ulong)field << 3) | (uint)t); }

        public void UInt64(int field, ulong v) { if (v == 0) return; Tag(field, WireType.Varint); Raw(v); }
        public void Int64(int field, long v) { if (v == 0) return; Tag(field, WireType.Varint); Raw((ulong)v); }
        public void UInt32(int field, uint v) { if (v == 0) return; Tag(field, WireType.Varint); Raw(v); }
        public void Int32(int field, int v) { if (v == 0) return; Tag(field, WireType.Varint); Raw((ulong)(long)v); }
        public void Bool(int field, bool v) { if (!v) return; Tag(field, WireType.Varint); Raw(1); }

        public void Float(int field, float v)
        {
            if (v == 0f) return;
            Tag(field, WireType.Fixed32);
            _b.AddRange(BitConverter.GetBytes(v));
        }

        public void String(int field, string s)
        {
            if (string.IsNullOrEmpty(s)) return;
            byte[] u = Encoding.UTF8.GetBytes(s);
            Tag(field, WireType.LengthDelimited);
            Raw((ulong)u.Length);
            _b.AddRange(u);
        }

        /// <summary>A nested message (written even when empty, so a oneof case is set).</summary>
        public void Message(int field, WireWriter inner)
        {
            Tag(field, WireType.LengthDelimited);
            Raw((ulong)inner._b.Count);
            _b.AddRange(inner._b);
        }

        public void PackedUInt32(int field, IList<uint> values)
        {
            if (values == null || values.Count == 0) return;
            var tmp = new WireWriter();
            foreach (uint v in values) tmp.Raw(v);
            Tag(field, WireType.LengthDelimited);
            Raw((ulong)tmp._b.Count);
            _b.AddRange(tmp._b);
        }

        public void PackedInt32(int field, IList<int> values)
        {
            if (values == null || values.Count == 0) return;
            var tmp = new WireWriter();
            foreach (int v in values) tmp.Raw((ulong)(long)v);
            Tag(field, WireType.LengthDelimited);
            Raw((ulong)tmp._b.Count);
            _b.AddRange(tmp._b);
        }
    
        /// <summary>Repeated sint32 (zig-zag), packed.</summary>
        public void PackedSInt32(int field, IList<int> values)
        {
            if (values == null || values.Count == 0) return;
            var tmp = new WireWriter();
            foreach (int v in values) tmp.Raw((uint)((v << 1) ^ (v >> 31)));
            Tag(field, WireType.LengthDelimited);
            Raw((ulong)tmp._b.Count);
            _b.AddRange(tmp._b);
        }

        public void Bytes(int field, byte[] b)
        {
            if (b == null || b.Length == 0) return;
            Tag(field, WireType.LengthDelimited);
            Raw((ulong)b.Length);
            _b.AddRange(b);
        }
    }
}
