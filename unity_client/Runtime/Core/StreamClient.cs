// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.Net.WebSockets;
using System.Threading;
using System.Threading.Tasks;
using Courtside.Core.Wire;

namespace Courtside.Core
{
    /// <summary>Connection states of a <see cref="StreamClient"/>.</summary>
    /// <remarks>Stalled: connected, but nothing arrived for <see cref="StreamClientOptions.StallFrameIntervals"/> frame
    /// intervals (a hung server or network); after <see cref="StreamClientOptions.StallReconnectMs"/> more the client
    /// drops the connection and reconnects.</remarks>
    public enum ConnectionState { Idle = 0, Connecting = 1, Open = 2, Waiting = 3, Stopped = 4, Stalled = 5 }

    /// <summary>Settings of a <see cref="StreamClient"/>.</summary>
    public sealed class StreamClientOptions
    {
        /// <summary>Messages held for the main thread; past it the oldest Frame is dropped (frames are full state,
        /// so the next one makes a viewer whole; Hello, Snapshot, Stats, Events and Pongs are never dropped).</summary>
        public int QueueCapacity = 64;
        /// <summary>First reconnect wait (ms), doubled after every failed attempt up to <see cref="MaxBackoffMs"/>,
        /// with ±20 % random jitter; reset after a connection that stayed open for 5 s.</summary>
        public int InitialBackoffMs = 500;
        public int MaxBackoffMs = 10000;
        /// <summary>Ping period (ms) for the clock offset; 0 = no pings.</summary>
        public int PingIntervalMs = 1000;
        /// <summary>Largest accepted message (bytes).</summary>
        public int MaxMessageBytes = 4 << 20;
        /// <summary>Connect timeout (ms).</summary>
        public int ConnectTimeoutMs = 5000;
        /// <summary>Sent after every (re)connect, or null for the server's default (everything).</summary>
        public Subscribe Subscribe;
        /// <summary>Receive watchdog: Stalled after this many frame intervals without any message (the interval is
        /// 1 / Hello.rate_hz; 100 ms before a Hello).</summary>
        public int StallFrameIntervals = 5;
        /// <summary>Stalled this long (ms) more: drop the connection and reconnect.</summary>
        public int StallReconnectMs = 3000;
        /// <summary>Watchdog check period (ms).</summary>
        public int WatchdogTickMs = 20;
    }

    /// <summary>
    /// The live stream over a WebSocket (System.Net.WebSockets.ClientWebSocket): a background task connects,
    /// reconnects with exponential back-off, decodes each binary message (malformed ones are counted and skipped)
    /// and queues it in a bounded queue; the owner calls <see cref="Drain"/> on its own (main) thread each frame.
    /// Pings go out every <see cref="StreamClientOptions.PingIntervalMs"/>; Pongs are queued like any message.
    /// </summary>
    public sealed class StreamClient : IDisposable
    {
        public readonly Uri Url;
        public readonly StreamClientOptions Options;
        private readonly Func<long> _clockUs;
        private readonly object _lock = new object();
        private readonly MessageQueue _queue;
        private readonly Queue<byte[]> _outbox = new Queue<byte[]>();
        private CancellationTokenSource _cts;
        private Task _task;
        private long _sequence;
        private readonly Random _rng = new Random();

        /// <summary>Current state (written by the background task).</summary>
        public volatile ConnectionState State = ConnectionState.Idle;
        /// <summary>Counters: messages received, malformed messages, connection attempts, connections made, stalls
        /// (watchdog), reconnects forced by the watchdog.</summary>
        public long Received, Malformed, Attempts, Connections, Stalls, StallReconnects;
        /// <summary>Unknown fields and payload types skipped, players dropped from frames (counted apart from
        /// <see cref="Malformed"/>; written by the network task).</summary>
        public readonly DecodeCounters Decode = new DecodeCounters();

        /// <summary>Frames dropped because the main thread did not drain the queue in time (or superseded while paused).</summary>
        public long Dropped { get { return _queue.Dropped; } }
        /// <summary>Stats, Pongs and Rosters coalesced while paused or full.</summary>
        public long Coalesced { get { return _queue.Coalesced; } }
        /// <summary>Frames waiting for <see cref="Drain"/>.</summary>
        public int PendingFrames { get { return _queue.PendingFrames; } }

        /// <summary>The app is in the background: hold at most one pending frame and coalesce stats (see
        /// <see cref="MessageQueue"/>). A consumer that stops draining is treated the same after 250 ms.</summary>
        public bool Paused { get { return _queue.Paused; } set { _queue.Paused = value; } }

        /// <summary>False while the stream is meant to be quiet (a paused replay): the watchdog then waits for pings
        /// (3 ping intervals) instead of frames.</summary>
        public volatile bool ExpectFrames = true;
        /// <summary>The last connection error, or null.</summary>
        public volatile string LastError;

        /// <param name="url">ws:// or wss:// address of the server</param>
        /// <param name="options">settings (null = defaults)</param>
        /// <param name="clockUs">the client clock in µs (null = <see cref="MonotonicClock.NowUs"/>)</param>
        public StreamClient(Uri url, StreamClientOptions options = null, Func<long> clockUs = null)
        {
            if (url == null) throw new ArgumentNullException("url");
            if (url.Scheme != "ws" && url.Scheme != "wss") throw new ArgumentException("url: expected ws:// or wss://, got " + url, "url");
            Url = url;
            Options = options ?? new StreamClientOptions();
            if (Options.QueueCapacity < 4) throw new ArgumentException("QueueCapacity must be at least 4", "options");
            _clockUs = clockUs ?? MonotonicClock.NowUs;
            _queue = new MessageQueue(Options.QueueCapacity, _clockUs);
            _queue.Recycle = Recycle;
        }

        private readonly Stack<Envelope> _pool = new Stack<Envelope>();
        private long _lastRecvUs;
        private long _frameIntervalUs = 100000;

        /// <summary>Hand a Frame's envelope back for reuse (<see cref="Drain"/> does it after its handler returns).</summary>
        public void Recycle(Envelope e)
        {
            if (e == null || e.Payload != PayloadCase.Frame) return;
            Pool(e);
        }

        // (also for envelopes nobody saw: unknown payloads, decodes that failed)
        private void Pool(Envelope e)
        {
            lock (_pool) { if (_pool.Count < Options.QueueCapacity + 4) _pool.Push(e); }
        }

        private Envelope RentEnvelope()
        {
            lock (_pool) return _pool.Count > 0 ? _pool.Pop() : null;
        }

        /// <summary>Start the background connection (no-op when running).</summary>
        public void Start()
        {
            if (_task != null && !_task.IsCompleted) return;
            _cts = new CancellationTokenSource();
            CancellationToken token = _cts.Token;
            _task = Task.Run(() => RunAsync(token));
        }

        /// <summary>Stop and wait up to <paramref name="waitMs"/> for the task to end.</summary>
        public void Stop(int waitMs = 2000)
        {
            if (_cts == null) return;
            _cts.Cancel();
            try { if (_task != null) _task.Wait(waitMs); } catch (AggregateException) { }
            State = ConnectionState.Stopped;
        }

        public void Dispose() { Stop(); }

        /// <summary>Messages waiting for <see cref="Drain"/>.</summary>
        public int Pending { get { return _queue.Count; } }

        /// <summary>Hand up to <paramref name="max"/> queued messages to <paramref name="handler"/>, oldest first, on
        /// the caller's thread. Returns how many were handed over. A Frame's envelope (and its Frame) is reused once
        /// the handler returns: convert it there (<see cref="StreamConvert.ToPlayerFrame"/>), do not keep it.</summary>
        public int Drain(Action<Received> handler, int max = int.MaxValue)
        {
            int n = 0;
            while (n < max)
            {
                Received r;
                if (!_queue.TryTake(out r)) break;
                handler(r);
                Recycle(r.Envelope);
                n++;
            }
            return n;
        }

        /// <summary>Queue a client message (already encoded, for example <see cref="Codec.EncodeSeek"/>).</summary>
        public void Send(byte[] message)
        {
            if (message == null) throw new ArgumentNullException("message");
            lock (_lock) { if (_outbox.Count < 64) _outbox.Enqueue(message); }
        }

        /// <summary>The next client sequence number.</summary>
        public ulong NextSequence() { return (ulong)Interlocked.Increment(ref _sequence); }

        private async Task RunAsync(CancellationToken token)
        {
            int backoff = Options.InitialBackoffMs;
            while (!token.IsCancellationRequested)
            {
                long openedAt = 0;
                State = ConnectionState.Connecting;
                Interlocked.Increment(ref Attempts);
                using (var ws = new ClientWebSocket())
                {
                    try
                    {
                        using (var timeout = CancellationTokenSource.CreateLinkedTokenSource(token))
                        {
                            timeout.CancelAfter(Options.ConnectTimeoutMs);
                            await ws.ConnectAsync(Url, timeout.Token).ConfigureAwait(false);
                        }
                        State = ConnectionState.Open;
                        Interlocked.Increment(ref Connections);
                        openedAt = _clockUs();
                        Interlocked.Exchange(ref _lastRecvUs, openedAt);
                        LastError = null;
                        if (Options.Subscribe != null) Send(Codec.EncodeSubscribe(Options.Subscribe, NextSequence(), _clockUs()));
                        using (var conn = CancellationTokenSource.CreateLinkedTokenSource(token))
                        {
                            Task sender = SendLoopAsync(ws, conn);
                            try { await ReceiveLoopAsync(ws, conn.Token).ConfigureAwait(false); }
                            finally { conn.Cancel(); }
                            try { await sender.ConfigureAwait(false); } catch (OperationCanceledException) { }
                        }
                    }
                    catch (OperationCanceledException) when (token.IsCancellationRequested) { break; }
                    catch (Exception e) { LastError = e.GetType().Name + ": " + e.Message; }
                }
                if (token.IsCancellationRequested) break;
                if (openedAt > 0 && _clockUs() - openedAt > 5000000) backoff = Options.InitialBackoffMs;
                if (State == ConnectionState.Stalled) backoff = Options.InitialBackoffMs; // the server was up: retry soon
                State = ConnectionState.Waiting;
                int wait = (int)(backoff * (0.8 + 0.4 * _rng.NextDouble()));
                try { await Task.Delay(wait, token).ConfigureAwait(false); } catch (OperationCanceledException) { break; }
                backoff = Math.Min(Options.MaxBackoffMs, backoff * 2);
            }
            State = ConnectionState.Stopped;
        }

        private async Task ReceiveLoopAsync(ClientWebSocket ws, CancellationToken token)
        {
            var buf = new byte[64 * 1024];
            var msg = new byte[64 * 1024];
            while (ws.State == WebSocketState.Open && !token.IsCancellationRequested)
            {
                int len = 0;
                WebSocketReceiveResult res;
                bool tooBig = false;
                do
                {
                    res = await ws.ReceiveAsync(new ArraySegment<byte>(buf), token).ConfigureAwait(false);
                    if (res.MessageType == WebSocketMessageType.Close) return;
                    if (len + res.Count > Options.MaxMessageBytes) tooBig = true;
                    if (!tooBig)
                    {
                        if (len + res.Count > msg.Length) Array.Resize(ref msg, Math.Max(msg.Length * 2, len + res.Count));
                        Buffer.BlockCopy(buf, 0, msg, len, res.Count);
                        len += res.Count;
                    }
                } while (!res.EndOfMessage);
                long now = _clockUs();
                if (tooBig || res.MessageType != WebSocketMessageType.Binary) { Interlocked.Increment(ref Malformed); continue; }
                Interlocked.Exchange(ref _lastRecvUs, now);
                if (State == ConnectionState.Stalled) State = ConnectionState.Open;
                Envelope rented = RentEnvelope();
                try
                {
                    Envelope e = Codec.DecodeEnvelope(msg, 0, len, Decode, rented);
                    Interlocked.Increment(ref Received);
                    if (e.Payload == PayloadCase.Unknown) { Pool(e); continue; }   // counted in Decode.UnknownPayloads
                    if (e.Payload == PayloadCase.Hello) Interlocked.Exchange(ref _frameIntervalUs, FrameIntervalUs(e.Hello.RateHz));
                    _queue.Add(new Received { Envelope = e, ClientRecvUs = now });
                }
                catch (WireFormatException ex)
                {
                    if (rented != null) Pool(rented);
                    Interlocked.Increment(ref Malformed);
                    LastError = "malformed message: " + ex.Message;
                }
            }
        }

        /// <summary>The expected time between frames (µs): the sensor rate of the Hello, or the subscription's
        /// max_rate_hz when that is lower (the server decimates to it); 100 ms when neither is known.</summary>
        public long FrameIntervalUs(float helloRateHz)
        {
            float hz = helloRateHz > 0.1f ? helloRateHz : 10f;
            Subscribe s = Options.Subscribe;
            if (s != null && s.MaxRateHz > 0.1f && s.MaxRateHz < hz) hz = s.MaxRateHz;
            return (long)(1e6 / hz);
        }

        /// <summary>How long (µs) the connection may stay quiet before it counts as stalled.</summary>
        public long StallAfterUs
        {
            get
            {
                long frames = Options.StallFrameIntervals * Interlocked.Read(ref _frameIntervalUs);
                return ExpectFrames ? frames : Math.Max(frames, 3000L * Math.Max(Options.PingIntervalMs, 1000));
            }
        }

        // the receive watchdog: Stalled after StallAfterUs of silence, reconnect after StallReconnectMs more
        private bool Watchdog(long now, CancellationTokenSource conn)
        {
            long quiet = now - Interlocked.Read(ref _lastRecvUs);
            long limit = StallAfterUs;
            if (quiet <= limit) return true;
            if (State == ConnectionState.Open)
            {
                State = ConnectionState.Stalled;
                Interlocked.Increment(ref Stalls);
                LastError = "stalled: no message for " + quiet / 1000 + " ms";
            }
            if (quiet <= limit + Options.StallReconnectMs * 1000L) return true;
            LastError = "stalled: no message for " + quiet / 1000 + " ms; reconnecting";
            Interlocked.Increment(ref StallReconnects);
            conn.Cancel();
            return false;
        }

        private async Task SendLoopAsync(ClientWebSocket ws, CancellationTokenSource conn)
        {
            CancellationToken token = conn.Token;
            long nextPing = _clockUs();
            ulong nonce = 0;
            while (ws.State == WebSocketState.Open && !token.IsCancellationRequested)
            {
                long now = _clockUs();
                if (!Watchdog(now, conn)) return;
                if (Options.PingIntervalMs > 0 && now >= nextPing)
                {
                    Send(Codec.EncodePing(now, ++nonce, NextSequence()));
                    nextPing = now + Options.PingIntervalMs * 1000L;
                }
                byte[] next = null;
                lock (_lock) { if (_outbox.Count > 0) next = _outbox.Dequeue(); }
                if (next != null)
                {
                    await ws.SendAsync(new ArraySegment<byte>(next), WebSocketMessageType.Binary, true, token).ConfigureAwait(false);
                    continue;
                }
                try { await Task.Delay(Options.WatchdogTickMs, token).ConfigureAwait(false); } catch (OperationCanceledException) { return; }
            }
        }
    }

    /// <summary>A monotonic clock in microseconds, anchored to the Unix epoch at start-up (offsets absorb the rest).</summary>
    public static class MonotonicClock
    {
        private static readonly long Epoch0 = (DateTime.UtcNow.Ticks - 621355968000000000L) / 10;
        private static readonly Stopwatch Watch = Stopwatch.StartNew();

        public static long NowUs() { return Epoch0 + (long)(Watch.ElapsedTicks * (1e6 / Stopwatch.Frequency)); }
    }
}
