// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;
using System.Collections.Generic;
using System.Runtime.InteropServices;
using System.Text;

namespace Courtside.Core.Wire
{
    /// <summary>A wire message could not be decoded; names the field and the reason.</summary>
    public sealed class WireFormatException : Exception
    {
        /// <summary>Dotted path of the field (for example "envelope.frame.players[3].joints_mm").</summary>
        public readonly string Field;
        public readonly string Reason;

        public WireFormatException(string field, string reason) : base(field + ": " + reason)
        {
            Field = field;
            Reason = reason;
        }
    }

    /// <summary>
    /// What a decode skipped or repaired instead of failing (shared by every reader of one decode, and across decodes
    /// when the caller keeps it): unknown fields and unknown payload types (a newer server), players dropped from a
    /// frame because their own fields were malformed. Counted apart from malformed messages.
    /// </summary>
    public sealed class DecodeCounters
    {
        /// <summary>Fields with a number this reader does not know (skipped).</summary>
        public long UnknownFields;
        /// <summary>Envelopes whose payload is of a type this reader does not know (skipped, not malformed).</summary>
        public long UnknownPayloads;
        /// <summary>Players left out of a Frame because their own fields were malformed (the rest of the frame stays).</summary>
        public long DroppedPlayers;
        /// <summary>Why the last player was dropped (field path and reason), or null.</summary>
        public string LastDropped;

        public void Reset() { UnknownFields = 0; UnknownPayloads = 0; DroppedPlayers = 0; LastDropped = null; }
    }

    /// <summary>Protocol-buffer wire types.</summary>
    public enum WireType { Varint = 0, Fixed64 = 1, LengthDelimited = 2, StartGroup = 3, EndGroup = 4, Fixed32 = 5 }

    /// <summary>
    /// A reader of the protocol-buffer wire format over a byte range (no allocation except strings, bytes and
    /// arrays). Usage: <c>while (r.Next()) switch (r.FieldNumber) { case 1: x = r.ReadUInt32(); break; default: r.Skip(); }</c>.
    /// Every malformed input raises <see cref="WireFormatException"/> naming <see cref="Path"/>.
    /// </summary>
    public struct WireReader
    {
        private readonly byte[] _buf;
        private int _pos;
        private readonly int _end;
        // the path is built only when asked for (an error): parent path, child name, index (-1 = none)
        private readonly string _parent;
        private readonly string _child;
        private readonly int _index;
        /// <summary>Where unknown fields are counted (null = not counted); passed on to nested readers.</summary>
        public readonly DecodeCounters Counters;
        /// <summary>Field number and wire type of the current field (after <see cref="Next"/>).</summary>
        public int FieldNumber;
        public WireType Type;

        public WireReader(byte[] buffer, int offset, int count, string path, DecodeCounters counters = null)
            : this(buffer, offset, count, path, null, -1, counters) { }

        private WireReader(byte[] buffer, int offset, int count, string parent, string child, int index, DecodeCounters counters)
        {
            if (buffer == null) throw new ArgumentNullException("buffer");
            if (offset < 0 || count < 0 || offset + count > buffer.Length) throw new ArgumentOutOfRangeException("count");
            _buf = buffer;
            _pos = offset;
            _end = offset + count;
            _parent = parent;
            _child = child;
            _index = index;
            Counters = counters;
            FieldNumber = 0;
            Type = WireType.Varint;
        }

        public WireReader(byte[] buffer, string path) : this(buffer, 0, buffer == null ? 0 : buffer.Length, path) { }

        /// <summary>Dotted field path of this message, for error messages (built on each call: not for hot paths).</summary>
        public string Path
        {
            get
            {
                string p = _child == null ? _parent : _parent + "." + _child;
                return _index < 0 ? p : p + "[" + _index + "]";
            }
        }

        private WireFormatException Fail(string reason)
        {
            return new WireFormatException(FieldNumber > 0 ? Path + "#" + FieldNumber : Path, reason);
        }

        /// <summary>Move to the next field; false at the end of the message.</summary>
        public bool Next()
        {
            if (_pos >= _end) return false;
            ulong tag = ReadRawVarint();
            int wt = (int)(tag & 7);
            ulong num = tag >> 3;
            if (num == 0 || num > 536870911) throw Fail("invalid field number " + num);
            if (wt > 5 || wt == 3 || wt == 4) throw Fail("unsupported wire type " + wt);
            FieldNumber = (int)num;
            Type = (WireType)wt;
            return true;
        }

        private ulong ReadRawVarint()
        {
            ulong v = 0;
            for (int shift = 0; shift < 70; shift += 7)
            {
                if (_pos >= _end) throw Fail("truncated varint");
                byte b = _buf[_pos++];
                v |= (ulong)(b & 0x7F) << shift;
                if ((b & 0x80) == 0) return v;
            }
            throw Fail("varint longer than 10 bytes");
        }

        private void Expect(WireType t)
        {
            if (Type != t) throw Fail("expected wire type " + t + ", got " + Type);
        }

        public ulong ReadUInt64() { Expect(WireType.Varint); return ReadRawVarint(); }
        public long ReadInt64() { Expect(WireType.Varint); return (long)ReadRawVarint(); }
        public uint ReadUInt32() { Expect(WireType.Varint); return (uint)ReadRawVarint(); }
        public int ReadInt32() { Expect(WireType.Varint); return (int)(long)ReadRawVarint(); }
        public bool ReadBool() { Expect(WireType.Varint); return ReadRawVarint() != 0; }
        public int ReadEnum() { return ReadInt32(); }

        /// <summary>A zig-zag encoded sint32.</summary>
        public int ReadSInt32() { Expect(WireType.Varint); return Zag((uint)ReadRawVarint()); }
        public long ReadSInt64() { Expect(WireType.Varint); ulong u = ReadRawVarint(); return (long)(u >> 1) ^ -(long)(u & 1); }

        private static int Zag(uint u) { return (int)(u >> 1) ^ -(int)(u & 1); }

        private uint RawFixed32()
        {
            if (_end - _pos < 4) throw Fail("truncated fixed32");
            uint v = (uint)(_buf[_pos] | (_buf[_pos + 1] << 8) | (_buf[_pos + 2] << 16) | (_buf[_pos + 3] << 24));
            _pos += 4;
            return v;
        }

        private ulong RawFixed64()
        {
            uint lo = RawFixed32();
            uint hi = RawFixed32();
            return lo | ((ulong)hi << 32);
        }

        [StructLayout(LayoutKind.Explicit)]
        private struct Bits32
        {
            [FieldOffset(0)] public uint U;
            [FieldOffset(0)] public float F;
        }

        public float ReadFloat()
        {
            Expect(WireType.Fixed32);
            return new Bits32 { U = RawFixed32() }.F;
        }

        public double ReadDouble() { Expect(WireType.Fixed64); return BitConverter.Int64BitsToDouble((long)RawFixed64()); }

        private int ReadLength()
        {
            Expect(WireType.LengthDelimited);
            ulong n = ReadRawVarint();
            if (n > (ulong)(_end - _pos)) throw Fail("length " + n + " runs past the end (" + (_end - _pos) + " bytes left)");
            return (int)n;
        }

        /// <summary>A reader over the current length-delimited field (a nested message).</summary>
        public WireReader ReadMessage(string path)
        {
            int n = ReadLength();
            var r = new WireReader(_buf, _pos, n, path, null, -1, Counters);
            _pos += n;
            return r;
        }

        /// <summary>A reader over the current nested message, named <c>Path.child[index]</c> (index -1: no index);
        /// the name is only put together when an error needs it.</summary>
        public WireReader ReadMessage(string child, int index)
        {
            int n = ReadLength();
            var r = new WireReader(_buf, _pos, n, Path, child, index, Counters);
            _pos += n;
            return r;
        }

        public string ReadString()
        {
            int n = ReadLength();
            string s;
            try { s = new UTF8Encoding(false, true).GetString(_buf, _pos, n); }
            catch (ArgumentException) { throw Fail("string is not valid UTF-8"); }
            _pos += n;
            return s;
        }

        /// <summary>Read a bytes field into <paramref name="into"/>, reusing it when it has the field's length.</summary>
        public void ReadBytesInto(ref byte[] into)
        {
            int n = ReadLength();
            if (into == null || into.Length != n) into = new byte[n];
            Buffer.BlockCopy(_buf, _pos, into, 0, n);
            _pos += n;
        }

        public byte[] ReadBytes()
        {
            int n = ReadLength();
            var b = new byte[n];
            Buffer.BlockCopy(_buf, _pos, b, 0, n);
            _pos += n;
            return b;
        }

        /// <summary>Append a repeated sint32 field (packed, or one unpacked element).</summary>
        public void ReadSInt32s(List<int> into)
        {
            if (Type == WireType.Varint) { into.Add(ReadSInt32()); return; }
            int n = ReadLength();
            int end = _pos + n;
            while (_pos < end) into.Add(Zag((uint)ReadRawVarintUntil(end)));
        }

        /// <summary>Append a repeated uint32 field (packed, or one unpacked element).</summary>
        public void ReadUInt32s(List<uint> into)
        {
            if (Type == WireType.Varint) { into.Add(ReadUInt32()); return; }
            int n = ReadLength();
            int end = _pos + n;
            while (_pos < end) into.Add((uint)ReadRawVarintUntil(end));
        }

        /// <summary>Append a repeated enum / int32 field (packed, or one unpacked element).</summary>
        public void ReadInt32s(List<int> into)
        {
            if (Type == WireType.Varint) { into.Add(ReadInt32()); return; }
            int n = ReadLength();
            int end = _pos + n;
            while (_pos < end) into.Add((int)(long)ReadRawVarintUntil(end));
        }

        /// <summary>Append a repeated float field (packed, or one unpacked element).</summary>
        public void ReadFloats(List<float> into)
        {
            if (Type == WireType.Fixed32) { into.Add(ReadFloat()); return; }
            int n = ReadLength();
            if (n % 4 != 0) throw Fail("packed floats of " + n + " bytes (not a multiple of 4)");
            if (!BitConverter.IsLittleEndian) throw Fail("big-endian hosts are not supported");
            for (int i = 0; i < n; i += 4) into.Add(BitConverter.ToSingle(_buf, _pos + i));
            _pos += n;
        }

        private ulong ReadRawVarintUntil(int end)
        {
            int saved = _pos;
            ulong v = ReadRawVarint();
            if (_pos > end) { _pos = saved; throw Fail("packed varint runs past its field"); }
            return v;
        }

        /// <summary>Skip a field this reader does not know (forward compatibility), counting it.</summary>
        public void SkipUnknown()
        {
            if (Counters != null) Counters.UnknownFields++;
            Skip();
        }

        /// <summary>Skip the current field.</summary>
        public void Skip()
        {
            switch (Type)
            {
                case WireType.Varint: ReadRawVarint(); break;
                case WireType.Fixed64: if (_end - _pos < 8) throw Fail("truncated fixed64"); _pos += 8; break;
                case WireType.Fixed32: if (_end - _pos < 4) throw Fail("truncated fixed32"); _pos += 4; break;
                case WireType.LengthDelimited: { int n = ReadLength(); _pos += n; break; }
                default: throw Fail("cannot skip wire type " + Type);
            }
        }
    }
}
