// Courtside.Runtime (Unity 2022.3 LTS / Unity 6): the live stream as a component.
using System;
using System.Collections.Generic;
using Courtside.Core;
using Courtside.Core.Wire;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>
    /// Connects to a Courtside server (WebSocket, reconnect with back-off, receive watchdog, bounded queue: Core's
    /// StreamClient), dispatches its messages on the main thread in Update, feeds frames into the jitter buffer and
    /// exposes the interpolated players of this frame in <see cref="Players"/>. Runs before other Courtside components.
    /// Steady state allocates nothing per frame (decode reuse, pooled frames and samples). While the app is paused or
    /// unfocused the queue holds at most one frame and coalesces stats.
    /// </summary>
    [DefaultExecutionOrder(-100)]
    [AddComponentMenu("Courtside/Courtside Connection")]
    public sealed class CourtsideConnection : MonoBehaviour
    {
        [Tooltip("Server address, e.g. ws://192.168.1.20:8765/ (add ?token=... for a private stream)")]
        public string serverUrl = "ws://127.0.0.1:8765/";
        [Tooltip("Playback delay behind the server (ms); must cover one frame interval (100 ms at 10 Hz) plus network jitter")]
        [Range(50, 1000)] public int delayMs = 200;
        [Tooltip("Longest extrapolation across missing frames (ms)")]
        [Range(0, 500)] public int maxExtrapolationMs = 150;
        [Tooltip("Messages held between frames; past it the oldest Frame is dropped")]
        [Range(8, 1024)] public int queueCapacity = 64;
        [Tooltip("Control token for Seek on a replay server (when it requires one)")]
        public string controlToken = "";
        [Tooltip("Connect on Start and whenever re-enabled")]
        public bool connectOnEnable = true;
        [Tooltip("Messages handled per Update at most (the rest wait for the next frame)")]
        public int maxMessagesPerFrame = 256;
        [Tooltip("Receive watchdog: 'Stalled' after this many frame intervals without a message")]
        [Range(2, 50)] public int stallFrameIntervals = 5;
        [Tooltip("Stalled this long (ms) more: drop the connection and reconnect")]
        [Range(500, 30000)] public int stallReconnectMs = 3000;
        [Tooltip("Remember the last server address on this device (PlayerPrefs) and use it at start")]
        public bool rememberServer = true;

        /// <summary>PlayerPrefs key of the remembered server address.</summary>
        public const string ServerPrefKey = "courtside.serverUrl";

        /// <summary>Everything that does not change during a game (null before the first Hello).</summary>
        public Hello Hello { get; private set; }
        /// <summary>Roster by player id (Hello plus Snapshot additions).</summary>
        public readonly Dictionary<int, PlayerProfile> Roster = new Dictionary<int, PlayerProfile>();
        /// <summary>Latest stats by player id.</summary>
        public readonly Dictionary<int, PlayerStatsMsg> LatestStats = new Dictionary<int, PlayerStatsMsg>();
        /// <summary>The players to draw this frame (interpolated; Unity frame). The states are the jitter buffer's and
        /// are reused next frame: copy what must last longer (<see cref="PlayerState.CopyFrom"/>).</summary>
        public readonly Dictionary<int, PlayerState> Players = new Dictionary<int, PlayerState>();
        /// <summary>How this frame's players were sampled.</summary>
        public SampleKind LastSample { get; private set; }
        /// <summary>Capture time (µs, server clock) shown this frame.</summary>
        public long PlaybackTimeUs { get; private set; }

        public event Action<Hello> HelloReceived;
        public event Action<Stats> StatsReceived;
        public event Action<Courtside.Core.Wire.Event> EventReceived;
        public event Action<Courtside.Core.Wire.Error> ErrorReceived;
        /// <summary>Roster entries changed after Hello (e.g. a track's measured body profile).</summary>
        public event Action<Roster> RosterReceived;

        public ConnectionState State { get { return _client != null ? _client.State : ConnectionState.Idle; } }
        public string LastError { get { return _client != null ? _client.LastError : _urlError; } }
        public JitterBuffer Buffer { get { return _buffer; } }
        /// <summary>The stream client (counters: received, malformed, stalls, decode counters), or null.</summary>
        public StreamClient Client { get { return _client; } }

        private StreamClient _client;
        private JitterBuffer _buffer;
        private uint _unitUm = 1000;
        private Action<Received> _handler;

        private string _urlError;

        private void Awake()
        {
            _handler = Handle;
            if (rememberServer)
            {
                string saved = PlayerPrefs.GetString(ServerPrefKey, "");
                if (saved.Length > 0) serverUrl = saved;
            }
        }

        /// <summary>Use another server (from the connection panel): validated, remembered, connected.</summary>
        /// <returns>null, or why the address is refused</returns>
        public string SetServer(string url)
        {
            Uri uri;
            url = (url ?? "").Trim();
            if (url.Length > 0 && url.IndexOf("://", StringComparison.Ordinal) < 0) url = "ws://" + url;
            if (url.Length > 0 && !url.EndsWith("/", StringComparison.Ordinal) && url.IndexOf('/', url.IndexOf("://", StringComparison.Ordinal) + 3) < 0) url += "/";
            if (!Uri.TryCreate(url, UriKind.Absolute, out uri) || (uri.Scheme != "ws" && uri.Scheme != "wss"))
                return "not a ws:// or wss:// address: '" + url + "'";
            serverUrl = url;
            if (rememberServer) { PlayerPrefs.SetString(ServerPrefKey, url); PlayerPrefs.Save(); }
            Connect();
            return null;
        }

        // the app in the background (Quest: headset off or the system menu; HoloLens: another app in focus): keep at
        // most one pending frame and coalesce stats until it is back
        private void OnApplicationPause(bool paused) { if (_client != null) _client.Paused = paused; }
        private void OnApplicationFocus(bool focused) { if (_client != null) _client.Paused = !focused; }

        private bool _started;

        // Connect in Start (not OnEnable): a component added from script gets its fields set before Start runs.
        private void Start()
        {
            _started = true;
            if (connectOnEnable && _client == null) Connect();
        }

        private void OnEnable()
        {
            if (_started && connectOnEnable) Connect();
        }

        private void OnDisable() { Disconnect(); }

        /// <summary>(Re)connect to <see cref="serverUrl"/>.</summary>
        public void Connect()
        {
            Disconnect();
            Uri uri;
            if (!Uri.TryCreate(serverUrl, UriKind.Absolute, out uri) || (uri.Scheme != "ws" && uri.Scheme != "wss"))
            {
                _urlError = "serverUrl must be ws://host:port/ or wss://..., got '" + serverUrl + "'";
                Debug.LogError("Courtside: " + _urlError, this);
                return;
            }
            _urlError = null;
            _buffer = new JitterBuffer(new JitterBufferOptions
            {
                DelayUs = delayMs * 1000L,
                MaxExtrapolationUs = maxExtrapolationMs * 1000L,
            });
            _client = new StreamClient(uri, new StreamClientOptions
            {
                QueueCapacity = queueCapacity, StallFrameIntervals = stallFrameIntervals, StallReconnectMs = stallReconnectMs,
            });
            _client.Start();
        }

        public void Disconnect()
        {
            if (_client != null) _client.Stop(500);
            _client = null;
        }

        private void Update()
        {
            if (_client == null) return;
            _client.Drain(_handler, maxMessagesPerFrame);
            PlaybackTimeUs = _buffer.PlaybackTimeUs(MonotonicClock.NowUs());
            LastSample = _buffer.Sample(PlaybackTimeUs, Players);
            _buffer.Trim(PlaybackTimeUs - 1000000);
        }

        private void Handle(Received r)
        {
            Envelope e = r.Envelope;
            switch (e.Payload)
            {
                case PayloadCase.Hello:
                    Hello = e.Hello;
                    if (e.Hello.PositionUnitUm != 0) _unitUm = e.Hello.PositionUnitUm;
                    Roster.Clear();
                    foreach (PlayerProfile p in e.Hello.Roster) Roster[(int)p.PlayerId] = p;
                    _buffer.Clear(); // a new connection or game: start afresh
                    string bad = e.Hello.Skeleton != null ? Courtside.Core.Skeleton.Mismatch(e.Hello.Skeleton.JointNames) : null;
                    if (bad != null) Debug.LogError("Courtside: the server's skeleton is not body-15 (" + bad + "); poses will be wrong", this);
                    if (HelloReceived != null) HelloReceived(e.Hello);
                    break;
                case PayloadCase.Snapshot:
                    foreach (PlayerProfile p in e.Snapshot.Roster) Roster[(int)p.PlayerId] = p;
                    if (e.Snapshot.Frame != null)
                        _buffer.Add(StreamConvert.ToPlayerFrame(e.Snapshot.Frame, e.CaptureTimeUs, e.SendTimeUs, _unitUm, _buffer.RentFrame()), r.ClientRecvUs);
                    if (e.Snapshot.Stats != null) KeepStats(e.Snapshot.Stats);
                    break;
                case PayloadCase.Frame:
                    // (the envelope and its Frame are reused once this returns: converted here into a pooled frame)
                    _buffer.Add(StreamConvert.ToPlayerFrame(e.Frame, e.CaptureTimeUs, e.SendTimeUs, _unitUm, _buffer.RentFrame()), r.ClientRecvUs);
                    break;
                case PayloadCase.Stats:
                    KeepStats(e.Stats);
                    break;
                case PayloadCase.Event:
                    if (EventReceived != null) EventReceived(e.Event);
                    break;
                case PayloadCase.Error:
                    Debug.LogWarning("Courtside server error " + e.Error.Code + " (" + e.Error.Field + "): " + e.Error.Message, this);
                    if (ErrorReceived != null) ErrorReceived(e.Error);
                    break;
                case PayloadCase.Roster:
                    foreach (PlayerProfile p in e.Roster.Players) Roster[(int)p.PlayerId] = p;
                    if (RosterReceived != null) RosterReceived(e.Roster);
                    break;
                case PayloadCase.Pong:
                    _buffer.Clock.AddRoundTrip(e.Pong.ClientTimeUs, e.Pong.ServerReceiveTimeUs, e.SendTimeUs, r.ClientRecvUs);
                    break;
            }
        }

        private void KeepStats(Stats s)
        {
            foreach (PlayerStatsMsg p in s.Players) LatestStats[(int)p.PlayerId] = p;
            if (StatsReceived != null) StatsReceived(s);
        }

        /// <summary>Replays: jump to a capture time (µs), or by a relative amount, and/or pause / resume / change speed.</summary>
        public void Seek(long timeUs = 0, long relativeUs = 0, float speed = 0f, bool pause = false, bool resume = false)
        {
            if (_client == null) return;
            if (Hello != null && !Hello.IsReplay) { Debug.LogWarning("Courtside: Seek needs a replay server", this); return; }
            var s = new Seek { TimeUs = timeUs, RelativeUs = relativeUs, Speed = speed, Pause = pause, Resume = resume, Token = controlToken };
            if (pause) _client.ExpectFrames = false;     // a paused replay is quiet: the watchdog waits for pongs instead
            if (resume || timeUs != 0 || relativeUs != 0) _client.ExpectFrames = true;
            _client.Send(Codec.EncodeSeek(s, _client.NextSequence(), MonotonicClock.NowUs()));
            // a jump: the server answers with a Snapshot at the new position; pause / resume / speed only change
            // the capture-vs-send lag, so re-learn it
            if (timeUs != 0 || relativeUs != 0) _buffer.Clear();
            else _buffer.ResetTiming();
        }
    }
}
