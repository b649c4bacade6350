// Courtside.Core: pure C# (7.x), no UnityEngine reference.
// Decoded forms of proto/courtside.proto (package courtside.v1), field numbers as in the .proto.
// Values stay in the wire's units (mm, mm/s, mrad, µs); StreamConvert turns frames into Unity metres.
using System.Collections.Generic;

namespace Courtside.Core.Wire
{
    /// <summary>Which payload an Envelope carries (the .proto's oneof field numbers).</summary>
    public enum PayloadCase
    {
        /// <summary>A payload field this reader does not know (a newer server): skipped, counted, not malformed.</summary>
        Unknown = -1,
        None = 0, Hello = 10, Snapshot = 11, Frame = 12, Stats = 13, Event = 14, Error = 15, Pong = 16, Roster = 17,
        Subscribe = 20, Ping = 21, Seek = 22,
    }

    public enum TrackStatus { Tentative = 0, Confirmed = 1, Lost = 2, Regained = 3, Left = 4 }
    public enum EventType { Unspecified = 0, Lost = 1, Regained = 2, Entered = 3, Left = 4 }
    public enum Channel { Unspecified = 0, Frames = 1, Stats = 2, Events = 3 }
    /// <summary>What a player's pose rests on (schema v3); Unspecified: joints present = estimated.</summary>
    public enum PoseState { Unspecified = 0, Estimated = 1, NotEstimated = 2, PointsOnly = 3, ImagesOnly = 4, Implausible = 5 }
    public enum ErrorCode { Unspecified = 0, Malformed = 1, Unsupported = 2, Unauthorized = 3, BadRequest = 4, NotReplay = 5, Internal = 6 }

    public sealed class Envelope
    {
        public uint SchemaVersion;
        public ulong Sequence;
        public long CaptureTimeUs;
        public long SendTimeUs;
        public PayloadCase Payload;
        public Hello Hello;
        public Snapshot Snapshot;
        public Frame Frame;
        public Stats Stats;
        public Event Event;
        public Error Error;
        public Pong Pong;
        public Roster Roster;
        public Subscribe Subscribe;
        public Ping Ping;
        public Seek Seek;
        // the Frame kept for reuse when this Envelope is decoded into again (Codec.DecodeEnvelope's reuse)
        internal Frame SpareFrame;
    }

    public sealed class Hello
    {
        public string ServerVersion = "";
        public uint SchemaVersion;
        public string GameId = "";
        public Court Court;
        public RigSummary Rig;
        public Skeleton Skeleton;
        public readonly List<PlayerProfile> Roster = new List<PlayerProfile>();
        public float RateHz;
        public bool IsReplay;
        public long StartTimeUs;
        public long EndTimeUs;
        public uint PositionUnitUm;
        public readonly List<int> Channels = new List<int>();
    }

    public sealed class Court
    {
        public string Name = "";
        public float LengthM;
        public float WidthM;
        public readonly List<Polyline> Lines = new List<Polyline>();
        /// <summary>Per hoop x, y, z, radius (mm, court frame).</summary>
        public readonly List<int> HoopsMm = new List<int>();
    }

    public sealed class Polyline
    {
        /// <summary>x0, y0, x1, y1, ... (mm, court frame)</summary>
        public readonly List<int> XyMm = new List<int>();
    }

    public sealed class RigSummary
    {
        public string Name = "";
        public readonly List<SensorPose> Lidars = new List<SensorPose>();
        public readonly List<SensorPose> Cameras = new List<SensorPose>();
    }

    public sealed class SensorPose
    {
        public string Id = "";
        public string Model = "";
        public readonly List<int> PositionMm = new List<int>();
        public uint ImageWidth;
        public uint ImageHeight;
        /// <summary>9 values, row-major, sensor to court.</summary>
        public readonly List<float> Rotation = new List<float>();
    }

    public sealed class Skeleton
    {
        public readonly List<string> JointNames = new List<string>();
        public readonly List<uint> Bones = new List<uint>();
        public string Name = "";
    }

    public sealed class PlayerProfile
    {
        public uint PlayerId;
        public uint Team;
        public uint Number;
        public string Name = "";
        public float HeightM;
        public float Build;
        public uint SkinRgb, HairRgb, ShoeRgb, KitRgb, ShortsRgb;
        /// <summary>Measured bone lengths (m), one per Hello skeleton bone; empty for a declared entry.</summary>
        public readonly List<float> BoneLengthM = new List<float>();
        /// <summary>0 = declared (not measured); else how sure the measured height / bones are, in [0, 1].</summary>
        public float ProfileConfidence;
        public uint ProfileFrames;
    }

    /// <summary>Roster entries that changed since Hello (e.g. a track's measured body profile).</summary>
    public sealed class Roster
    {
        public readonly List<PlayerProfile> Players = new List<PlayerProfile>();
    }

    public sealed class Snapshot
    {
        public Frame Frame;
        public Stats Stats;
        public readonly List<Event> RecentEvents = new List<Event>();
        public readonly List<PlayerProfile> Roster = new List<PlayerProfile>();
    }

    public sealed class Frame
    {
        public ulong FrameId;
        public readonly List<WirePlayer> Players = new List<WirePlayer>();
        /// <summary>Players left out because their own fields were malformed (the rest of the frame stands).</summary>
        public int DroppedPlayers;
        private readonly List<WirePlayer> _spare = new List<WirePlayer>();

        /// <summary>Empty the frame for reuse, keeping its player objects for <see cref="TakePlayer"/>.</summary>
        public void Recycle()
        {
            for (int i = 0; i < Players.Count; i++) _spare.Add(Players[i]);
            Players.Clear();
            FrameId = 0;
            DroppedPlayers = 0;
        }

        /// <summary>A cleared player object (reused when one is spare).</summary>
        public WirePlayer TakePlayer()
        {
            if (_spare.Count == 0) return new WirePlayer();
            WirePlayer p = _spare[_spare.Count - 1];
            _spare.RemoveAt(_spare.Count - 1);
            p.Reset();
            return p;
        }

        /// <summary>Give back a player object taken with <see cref="TakePlayer"/> and not added.</summary>
        public void GiveBack(WirePlayer p) { _spare.Add(p); }
    }

    /// <summary>The .proto's PlayerState (renamed: Core's own PlayerState holds Unity-frame metres).</summary>
    public sealed class WirePlayer
    {
        public uint PlayerId;
        public TrackStatus Status;
        public readonly List<int> PositionMm = new List<int>();
        public readonly List<int> VelocityMmS = new List<int>();
        public int YawMrad;
        public readonly List<int> SizeMm = new List<int>();
        /// <summary>15 x (x, y, z) mm relative to <see cref="PositionMm"/>; empty without a pose.</summary>
        public readonly List<int> JointsMm = new List<int>();
        /// <summary>15 bytes (confidence x 255) or null / empty (all 1.0).</summary>
        public byte[] JointConfidence;
        public float Score;
        public PoseState PoseState;
        /// <summary>The player identity of this track (schema v4); 0 = not identified.</summary>
        public uint IdentityId;
        private byte[] _confidenceStore;

        /// <summary>Every field back to its default (the lists and the confidence buffer are kept for reuse).</summary>
        public void Reset()
        {
            PlayerId = 0; Status = TrackStatus.Tentative; YawMrad = 0; Score = 0f; PoseState = PoseState.Unspecified; IdentityId = 0;
            PositionMm.Clear(); VelocityMmS.Clear(); SizeMm.Clear(); JointsMm.Clear();
            JointConfidence = null;
        }

        internal void ReadConfidence(ref WireReader r)
        {
            r.ReadBytesInto(ref _confidenceStore);
            JointConfidence = _confidenceStore;
        }
    }

    public sealed class Stats
    {
        public ulong FrameId;
        public readonly List<PlayerStatsMsg> Players = new List<PlayerStatsMsg>();
        /// <summary>Schema v5: the game clock at the Envelope's capture time; null when the server has none.</summary>
        public GameClock Clock;
    }

    /// <summary>The game clock (schema v5). While Running, advance ElapsedS with capture time (capped at
    /// PeriodLengthS); show PeriodLengthS - ElapsedS when CountsDown, else OffsetS + ElapsedS.</summary>
    public sealed class GameClock
    {
        public uint Period, Periods;
        public float PeriodLengthS, ElapsedS, OffsetS;
        public bool Running, Ended, InPlay, CountsDown;
        public string Sport;

        /// <summary>The clock as shown, seconds, <paramref name="sinceS"/> seconds of capture time after this message.</summary>
        public float ShownSeconds(float sinceS = 0f)
        {
            float e = ElapsedS + (Running && sinceS > 0f ? sinceS : 0f);
            if (PeriodLengthS > 0f && e > PeriodLengthS) e = PeriodLengthS;
            return CountsDown ? PeriodLengthS - e : OffsetS + e;
        }
    }

    public sealed class PlayerStatsMsg
    {
        public uint PlayerId;
        public float PlayingTimeS, DistanceM, SpeedMps, MeanSpeedMps, TopSpeedMps, SprintDistanceM, SprintTimeS;
        public uint SprintCount;
        public float JogTimeS;
        public uint Accelerations, Decelerations;
        public float MetresPerMinute;
        public readonly List<float> MeanPosition = new List<float>();
        public readonly Dictionary<string, float> ZoneTimeS = new Dictionary<string, float>();
        public readonly Dictionary<string, float> ZoneDistanceM = new Dictionary<string, float>();
        public uint HeatmapNx, HeatmapNy;
        public readonly List<float> Heatmap = new List<float>();
        /// <summary>Schema v4: = PlayerId when the stats are kept per player identity; 0 = per track id.</summary>
        public uint IdentityId;
    }

    public sealed class Event
    {
        public EventType Type;
        public uint PlayerId;
        public ulong FrameId;
        public long TimeUs;
        public readonly List<int> PositionMm = new List<int>();
        public string Detail = "";
    }

    public sealed class Error
    {
        public ErrorCode Code;
        public string Message = "";
        public string Field = "";
        public bool Fatal;
    }

    public sealed class Pong
    {
        public long ClientTimeUs;
        public long ServerReceiveTimeUs;
        public ulong Nonce;
    }

    public sealed class Subscribe
    {
        public readonly List<int> Channels = new List<int>();
        public readonly List<uint> PlayerIds = new List<uint>();
        public float MaxRateHz;
        public string Token = "";
        public bool JointsOff;
    }

    public sealed class Ping
    {
        public long ClientTimeUs;
        public ulong Nonce;
    }

    public sealed class Seek
    {
        public long TimeUs;
        public long RelativeUs;
        public float Speed;
        public bool Pause;
        public bool Resume;
        public string Token = "";
    }
}
