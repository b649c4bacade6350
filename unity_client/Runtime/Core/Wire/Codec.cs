// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;
using System.Collections.Generic;

namespace Courtside.Core.Wire
{
    /// <summary>
    /// Decodes server Envelopes and encodes the client's messages (proto/courtside.proto, courtside.v1).
    /// Unknown fields are skipped (newer servers stay readable); a malformed message raises
    /// <see cref="WireFormatException"/> naming the field path.
    /// </summary>
    public static partial class Codec
    {
        /// <summary>The schema version this reader was written for (SCHEMA_VERSION_CURRENT).</summary>
        public const uint SchemaVersion = 5;

        /// <summary>Decode one WebSocket binary message.</summary>
        /// <exception cref="WireFormatException">malformed bytes or no payload</exception>
        public static Envelope DecodeEnvelope(byte[] data) { return DecodeEnvelope(data, 0, data == null ? 0 : data.Length); }

        /// <summary>
        /// Decode one Envelope. A payload of a type this reader does not know gives <see cref="PayloadCase.Unknown"/>
        /// (counted in <paramref name="counters"/>, not an error); a player whose own fields are malformed is left
        /// out of its Frame (counted) and the frame stands.
        /// </summary>
        /// <param name="counters">where unknown fields, unknown payloads and dropped players are counted (or null)</param>
        /// <param name="reuse">an Envelope to decode into (its Frame and player objects are reused: nothing is
        /// allocated for a Frame in steady state), or null for a new one</param>
        public static Envelope DecodeEnvelope(byte[] data, int offset, int count, DecodeCounters counters = null, Envelope reuse = null)
        {
            if (data == null) throw new WireFormatException("envelope", "no data");
            var r = new WireReader(data, offset, count, "envelope", counters);
            Envelope e = reuse ?? new Envelope();
            e.SchemaVersion = 0; e.Sequence = 0; e.CaptureTimeUs = 0; e.SendTimeUs = 0;
            SetPayload(e, PayloadCase.None);
            bool unknown = false;
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: e.SchemaVersion = r.ReadUInt32(); break;
                    case 2: e.Sequence = r.ReadUInt64(); break;
                    case 3: e.CaptureTimeUs = r.ReadInt64(); break;
                    case 4: e.SendTimeUs = r.ReadInt64(); break;
                    case 10: SetPayload(e, PayloadCase.Hello); e.Hello = ReadHello(r.ReadMessage("envelope.hello")); break;
                    case 11: SetPayload(e, PayloadCase.Snapshot); e.Snapshot = ReadSnapshot(r.ReadMessage("envelope.snapshot")); break;
                    case 12:
                        {
                            SetPayload(e, PayloadCase.Frame);
                            Frame f = e.SpareFrame ?? new Frame();
                            e.SpareFrame = f;
                            f.Recycle();
                            ReadFrameInto(r.ReadMessage("envelope.frame"), f);
                            e.Frame = f;
                            break;
                        }
                    case 13: SetPayload(e, PayloadCase.Stats); e.Stats = ReadStats(r.ReadMessage("envelope.stats")); break;
                    case 14: SetPayload(e, PayloadCase.Event); e.Event = ReadEvent(r.ReadMessage("envelope.event")); break;
                    case 15: SetPayload(e, PayloadCase.Error); e.Error = ReadError(r.ReadMessage("envelope.error")); break;
                    case 16: SetPayload(e, PayloadCase.Pong); e.Pong = ReadPong(r.ReadMessage("envelope.pong")); break;
                    case 17: SetPayload(e, PayloadCase.Roster); e.Roster = ReadRoster(r.ReadMessage("envelope.roster")); break;
                    case 20: SetPayload(e, PayloadCase.Subscribe); e.Subscribe = ReadSubscribe(r.ReadMessage("envelope.subscribe")); break;
                    case 21: SetPayload(e, PayloadCase.Ping); e.Ping = ReadPing(r.ReadMessage("envelope.ping")); break;
                    case 22: SetPayload(e, PayloadCase.Seek); e.Seek = ReadSeek(r.ReadMessage("envelope.seek")); break;
                    default: unknown = true; r.SkipUnknown(); break;
                }
            }
            if (e.Payload == PayloadCase.None)
            {
                if (!unknown) throw new WireFormatException("envelope.payload", "no payload set");
                e.Payload = PayloadCase.Unknown;
                if (counters != null) counters.UnknownPayloads++;
            }
            return e;
        }

        // protobuf semantics: the last oneof field on the wire wins.
        private static void SetPayload(Envelope e, PayloadCase c)
        {
            e.Payload = c;
            e.Hello = null; e.Snapshot = null; e.Frame = null; e.Stats = null; e.Event = null;
            e.Error = null; e.Pong = null; e.Roster = null; e.Subscribe = null; e.Ping = null; e.Seek = null;
        }

        public static Hello ReadHello(WireReader r)
        {
            var m = new Hello();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.ServerVersion = r.ReadString(); break;
                    case 2: m.SchemaVersion = r.ReadUInt32(); break;
                    case 3: m.GameId = r.ReadString(); break;
                    case 4: m.Court = ReadCourt(r.ReadMessage(r.Path + ".court")); break;
                    case 5: m.Rig = ReadRig(r.ReadMessage(r.Path + ".rig")); break;
                    case 6: m.Skeleton = ReadSkeleton(r.ReadMessage(r.Path + ".skeleton")); break;
                    case 7: m.Roster.Add(ReadProfile(r.ReadMessage(r.Path + ".roster[" + m.Roster.Count + "]"))); break;
                    case 8: m.RateHz = r.ReadFloat(); break;
                    case 9: m.IsReplay = r.ReadBool(); break;
                    case 10: m.StartTimeUs = r.ReadInt64(); break;
                    case 11: m.EndTimeUs = r.ReadInt64(); break;
                    case 12: m.PositionUnitUm = r.ReadUInt32(); break;
                    case 13: r.ReadInt32s(m.Channels); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Court ReadCourt(WireReader r)
        {
            var m = new Court();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Name = r.ReadString(); break;
                    case 2: m.LengthM = r.ReadFloat(); break;
                    case 3: m.WidthM = r.ReadFloat(); break;
                    case 4:
                        {
                            var pr = r.ReadMessage(r.Path + ".lines[" + m.Lines.Count + "]");
                            var p = new Polyline();
                            while (pr.Next()) { if (pr.FieldNumber == 1) pr.ReadSInt32s(p.XyMm); else pr.SkipUnknown(); }
                            m.Lines.Add(p);
                            break;
                        }
                    case 5: r.ReadSInt32s(m.HoopsMm); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static RigSummary ReadRig(WireReader r)
        {
            var m = new RigSummary();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Name = r.ReadString(); break;
                    case 2: m.Lidars.Add(ReadSensor(r.ReadMessage(r.Path + ".lidars[" + m.Lidars.Count + "]"))); break;
                    case 3: m.Cameras.Add(ReadSensor(r.ReadMessage(r.Path + ".cameras[" + m.Cameras.Count + "]"))); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        private static SensorPose ReadSensor(WireReader r)
        {
            var m = new SensorPose();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Id = r.ReadString(); break;
                    case 2: m.Model = r.ReadString(); break;
                    case 3: r.ReadSInt32s(m.PositionMm); break;
                    case 4: m.ImageWidth = r.ReadUInt32(); break;
                    case 5: m.ImageHeight = r.ReadUInt32(); break;
                    case 6: r.ReadFloats(m.Rotation); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Skeleton ReadSkeleton(WireReader r)
        {
            var m = new Skeleton();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.JointNames.Add(r.ReadString()); break;
                    case 2: r.ReadUInt32s(m.Bones); break;
                    case 3: m.Name = r.ReadString(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static PlayerProfile ReadProfile(WireReader r)
        {
            var m = new PlayerProfile();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.PlayerId = r.ReadUInt32(); break;
                    case 2: m.Team = r.ReadUInt32(); break;
                    case 3: m.Number = r.ReadUInt32(); break;
                    case 4: m.Name = r.ReadString(); break;
                    case 5: m.HeightM = r.ReadFloat(); break;
                    case 6: m.Build = r.ReadFloat(); break;
                    case 7: m.SkinRgb = r.ReadUInt32(); break;
                    case 8: m.HairRgb = r.ReadUInt32(); break;
                    case 9: m.ShoeRgb = r.ReadUInt32(); break;
                    case 10: m.KitRgb = r.ReadUInt32(); break;
                    case 11: m.ShortsRgb = r.ReadUInt32(); break;
                    case 12: r.ReadFloats(m.BoneLengthM); break;
                    case 13: m.ProfileConfidence = r.ReadFloat(); break;
                    case 14: m.ProfileFrames = r.ReadUInt32(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Roster ReadRoster(WireReader r)
        {
            var m = new Roster();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Players.Add(ReadProfile(r.ReadMessage(r.Path + ".players[" + m.Players.Count + "]"))); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Snapshot ReadSnapshot(WireReader r)
        {
            var m = new Snapshot();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Frame = ReadFrame(r.ReadMessage(r.Path + ".frame")); break;
                    case 2: m.Stats = ReadStats(r.ReadMessage(r.Path + ".stats")); break;
                    case 3: m.RecentEvents.Add(ReadEvent(r.ReadMessage(r.Path + ".recent_events[" + m.RecentEvents.Count + "]"))); break;
                    case 4: m.Roster.Add(ReadProfile(r.ReadMessage(r.Path + ".roster[" + m.Roster.Count + "]"))); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Frame ReadFrame(WireReader r)
        {
            var m = new Frame();
            ReadFrameInto(r, m);
            return m;
        }

        /// <summary>Read a Frame into an emptied <paramref name="m"/> (see <see cref="Frame.Recycle"/>). A player whose
        /// own fields are malformed is dropped and counted; a length that runs past the frame still fails it.</summary>
        public static void ReadFrameInto(WireReader r, Frame m)
        {
            int seen = 0;
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.FrameId = r.ReadUInt64(); break;
                    case 2:
                        {
                            WireReader pr = r.ReadMessage("players", seen++);
                            WirePlayer p = m.TakePlayer();
                            try
                            {
                                ReadPlayerInto(pr, p);
                                m.Players.Add(p);
                            }
                            catch (WireFormatException ex)
                            {
                                m.GiveBack(p);
                                m.DroppedPlayers++;
                                if (r.Counters != null) { r.Counters.DroppedPlayers++; r.Counters.LastDropped = ex.Message; }
                            }
                            break;
                        }
                    default: r.SkipUnknown(); break;
                }
            }
        }

        public static WirePlayer ReadPlayer(WireReader r)
        {
            var m = new WirePlayer();
            ReadPlayerInto(r, m);
            return m;
        }

        /// <summary>Read a PlayerState into a cleared <paramref name="m"/> (see <see cref="WirePlayer.Reset"/>).</summary>
        public static void ReadPlayerInto(WireReader r, WirePlayer m)
        {
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.PlayerId = r.ReadUInt32(); break;
                    case 2: m.Status = (TrackStatus)r.ReadEnum(); break;
                    case 3: r.ReadSInt32s(m.PositionMm); break;
                    case 4: r.ReadSInt32s(m.VelocityMmS); break;
                    case 5: m.YawMrad = r.ReadSInt32(); break;
                    case 6: r.ReadSInt32s(m.SizeMm); break;
                    case 7: r.ReadSInt32s(m.JointsMm); break;
                    case 8: m.ReadConfidence(ref r); break;
                    case 9: m.Score = r.ReadFloat(); break;
                    case 10: m.PoseState = (PoseState)r.ReadEnum(); break;
                    case 11: m.IdentityId = r.ReadUInt32(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            // (the path string is only put together for an error)
            if (m.PositionMm.Count != 3) throw new WireFormatException(r.Path + ".position_mm", "expected 3 values, got " + m.PositionMm.Count);
            if (m.VelocityMmS.Count != 0 && m.VelocityMmS.Count != 3) throw new WireFormatException(r.Path + ".velocity_mm_s", "expected 3 values, got " + m.VelocityMmS.Count);
            if (m.SizeMm.Count != 0 && m.SizeMm.Count != 3) throw new WireFormatException(r.Path + ".size_mm", "expected 3 values, got " + m.SizeMm.Count);
            if (m.JointsMm.Count != 0 && m.JointsMm.Count != 45) throw new WireFormatException(r.Path + ".joints_mm", "expected 45 values, got " + m.JointsMm.Count);
            if (m.JointConfidence != null && m.JointConfidence.Length != 0 && m.JointConfidence.Length != 15)
                throw new WireFormatException(r.Path + ".joint_confidence", "expected 15 bytes, got " + m.JointConfidence.Length);
        }

        public static Stats ReadStats(WireReader r)
        {
            var m = new Stats();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.FrameId = r.ReadUInt64(); break;
                    case 2: m.Players.Add(ReadPlayerStats(r.ReadMessage(r.Path + ".players[" + m.Players.Count + "]"))); break;
                    case 3: m.Clock = ReadGameClock(r.ReadMessage(r.Path + ".clock")); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        /// <summary>The game clock of a Stats message (schema v5).</summary>
        public static GameClock ReadGameClock(WireReader r)
        {
            var m = new GameClock();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Period = r.ReadUInt32(); break;
                    case 2: m.Periods = r.ReadUInt32(); break;
                    case 3: m.PeriodLengthS = r.ReadFloat(); break;
                    case 4: m.ElapsedS = r.ReadFloat(); break;
                    case 5: m.Running = r.ReadBool(); break;
                    case 6: m.Ended = r.ReadBool(); break;
                    case 7: m.InPlay = r.ReadBool(); break;
                    case 8: m.CountsDown = r.ReadBool(); break;
                    case 9: m.OffsetS = r.ReadFloat(); break;
                    case 10: m.Sport = r.ReadString(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        private static PlayerStatsMsg ReadPlayerStats(WireReader r)
        {
            var m = new PlayerStatsMsg();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.PlayerId = r.ReadUInt32(); break;
                    case 2: m.PlayingTimeS = r.ReadFloat(); break;
                    case 3: m.DistanceM = r.ReadFloat(); break;
                    case 4: m.SpeedMps = r.ReadFloat(); break;
                    case 5: m.MeanSpeedMps = r.ReadFloat(); break;
                    case 6: m.TopSpeedMps = r.ReadFloat(); break;
                    case 7: m.SprintDistanceM = r.ReadFloat(); break;
                    case 8: m.SprintTimeS = r.ReadFloat(); break;
                    case 9: m.SprintCount = r.ReadUInt32(); break;
                    case 10: m.JogTimeS = r.ReadFloat(); break;
                    case 11: m.Accelerations = r.ReadUInt32(); break;
                    case 12: m.Decelerations = r.ReadUInt32(); break;
                    case 13: m.MetresPerMinute = r.ReadFloat(); break;
                    case 14: r.ReadFloats(m.MeanPosition); break;
                    case 15: ReadMapEntry(r.ReadMessage(r.Path + ".zone_time_s"), m.ZoneTimeS); break;
                    case 16: ReadMapEntry(r.ReadMessage(r.Path + ".zone_distance_m"), m.ZoneDistanceM); break;
                    case 17: m.HeatmapNx = r.ReadUInt32(); break;
                    case 18: m.HeatmapNy = r.ReadUInt32(); break;
                    case 19: r.ReadFloats(m.Heatmap); break;
                    case 20: m.IdentityId = r.ReadUInt32(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            if (m.Heatmap.Count != (long)m.HeatmapNx * m.HeatmapNy)
                throw new WireFormatException(r.Path + ".heatmap", m.Heatmap.Count + " values for a " + m.HeatmapNx + " x " + m.HeatmapNy + " grid");
            return m;
        }

        // map<string, float> entry: key = 1, value = 2 (the last entry for a key wins).
        private static void ReadMapEntry(WireReader r, Dictionary<string, float> into)
        {
            string k = "";
            float v = 0f;
            while (r.Next())
            {
                if (r.FieldNumber == 1) k = r.ReadString();
                else if (r.FieldNumber == 2) v = r.ReadFloat();
                else r.SkipUnknown();
            }
            into[k] = v;
        }

        public static Event ReadEvent(WireReader r)
        {
            var m = new Event();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Type = (EventType)r.ReadEnum(); break;
                    case 2: m.PlayerId = r.ReadUInt32(); break;
                    case 3: m.FrameId = r.ReadUInt64(); break;
                    case 4: m.TimeUs = r.ReadInt64(); break;
                    case 5: r.ReadSInt32s(m.PositionMm); break;
                    case 6: m.Detail = r.ReadString(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Error ReadError(WireReader r)
        {
            var m = new Error();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.Code = (ErrorCode)r.ReadEnum(); break;
                    case 2: m.Message = r.ReadString(); break;
                    case 3: m.Field = r.ReadString(); break;
                    case 4: m.Fatal = r.ReadBool(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Pong ReadPong(WireReader r)
        {
            var m = new Pong();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.ClientTimeUs = r.ReadInt64(); break;
                    case 2: m.ServerReceiveTimeUs = r.ReadInt64(); break;
                    case 3: m.Nonce = r.ReadUInt64(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Subscribe ReadSubscribe(WireReader r)
        {
            var m = new Subscribe();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: r.ReadInt32s(m.Channels); break;
                    case 2: r.ReadUInt32s(m.PlayerIds); break;
                    case 3: m.MaxRateHz = r.ReadFloat(); break;
                    case 4: m.Token = r.ReadString(); break;
                    case 5: m.JointsOff = r.ReadBool(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Ping ReadPing(WireReader r)
        {
            var m = new Ping();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.ClientTimeUs = r.ReadInt64(); break;
                    case 2: m.Nonce = r.ReadUInt64(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }

        public static Seek ReadSeek(WireReader r)
        {
            var m = new Seek();
            while (r.Next())
            {
                switch (r.FieldNumber)
                {
                    case 1: m.TimeUs = r.ReadInt64(); break;
                    case 2: m.RelativeUs = r.ReadInt64(); break;
                    case 3: m.Speed = r.ReadFloat(); break;
                    case 4: m.Pause = r.ReadBool(); break;
                    case 5: m.Resume = r.ReadBool(); break;
                    case 6: m.Token = r.ReadString(); break;
                    default: r.SkipUnknown(); break;
                }
            }
            return m;
        }
    }
}
