// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;
using System.Collections.Generic;
using Courtside.Core.Wire;

namespace Courtside.Core
{
    /// <summary>A decoded message with the client time it arrived at.</summary>
    public struct Received
    {
        public Envelope Envelope;
        public long ClientRecvUs;
    }

    /// <summary>
    /// The thread-safe bounded queue between the network task and the main thread (no allocation per message).
    ///
    /// Running: past <see cref="Capacity"/> the oldest Frame is dropped (frames are full state: the next one makes a
    /// viewer whole), then the older of two Stats, then the oldest Pong, then the oldest Event; Hello, Snapshot,
    /// Roster and Error are never dropped.
    ///
    /// Paused (<see cref="Paused"/> set by the app, or nobody took a message for <see cref="StaleAfterUs"/>: an app
    /// in the background): a new Frame replaces the pending one (at most one pending frame), a new Stats replaces the
    /// pending Stats and a new Pong the pending Pong (coalesced), a Roster is merged into the pending Roster by
    /// player id; Events stay, bounded by <see cref="Capacity"/>.
    /// </summary>
    public sealed class MessageQueue
    {
        public readonly int Capacity;
        /// <summary>No take for this long (µs) counts as paused (0 = only the explicit <see cref="Paused"/>).</summary>
        public long StaleAfterUs = 250000;
        private readonly List<Received> _items;
        private readonly object _lock = new object();
        private readonly Func<long> _clockUs;
        private long _lastTakeUs;
        private volatile bool _paused;
        private long _dropped, _coalesced, _droppedOther;

        /// <summary>Called (on the adding thread) with the envelope of every frame the queue drops, for reuse.</summary>
        public Action<Envelope> Recycle;

        /// <param name="capacity">messages held while running (at least 1)</param>
        /// <param name="clockUs">a clock in µs for the stale-consumer rule (null = <see cref="MonotonicClock.NowUs"/>)</param>
        public MessageQueue(int capacity, Func<long> clockUs = null)
        {
            if (capacity < 1) throw new ArgumentOutOfRangeException("capacity", "capacity must be at least 1");
            Capacity = capacity;
            _items = new List<Received>(capacity + 8);
            _clockUs = clockUs ?? MonotonicClock.NowUs;
            _lastTakeUs = _clockUs();
        }

        public int Count { get { lock (_lock) return _items.Count; } }

        /// <summary>Set by the app while it is in the background (OnApplicationPause / focus loss).</summary>
        public bool Paused { get { return _paused; } set { _paused = value; } }

        /// <summary>Frames dropped so far (queue full, or superseded while paused).</summary>
        public long Dropped { get { lock (_lock) return _dropped; } }
        /// <summary>Stats, Pongs and Rosters merged into a pending one while paused or full.</summary>
        public long Coalesced { get { lock (_lock) return _coalesced; } }
        /// <summary>Pongs and Events dropped because the queue was full.</summary>
        public long DroppedOther { get { lock (_lock) return _droppedOther; } }

        /// <summary>Frames waiting (at most one while paused).</summary>
        public int PendingFrames { get { lock (_lock) return CountOf(PayloadCase.Frame); } }

        private int CountOf(PayloadCase c)
        {
            int n = 0;
            for (int i = 0; i < _items.Count; i++) if (PayloadOf(_items[i]) == c) n++;
            return n;
        }

        private static PayloadCase PayloadOf(Received r) { return r.Envelope != null ? r.Envelope.Payload : PayloadCase.None; }

        private int IndexOf(PayloadCase c)
        {
            for (int i = 0; i < _items.Count; i++) if (PayloadOf(_items[i]) == c) return i;
            return -1;
        }

        private bool IsPaused()
        {
            return _paused || (StaleAfterUs > 0 && _clockUs() - _lastTakeUs > StaleAfterUs);
        }

        /// <summary>Append a message; false when something was dropped or coalesced to make room.</summary>
        public bool Add(Received r)
        {
            lock (_lock)
            {
                PayloadCase c = PayloadOf(r);
                if (IsPaused() && Coalesce(r, c)) return false;
                _items.Add(r);
                if (_items.Count <= Capacity) return true;
                return !MakeRoom();
            }
        }

        // paused: the newest Frame / Stats / Pong replaces the pending one; a Roster merges into the pending one
        private bool Coalesce(Received r, PayloadCase c)
        {
            if (c == PayloadCase.Roster)
            {
                int k = IndexOf(PayloadCase.Roster);
                if (k < 0) return false;
                MergeRoster(_items[k].Envelope.Roster, r.Envelope.Roster);
                _coalesced++;
                return true;
            }
            if (c == PayloadCase.Event)
            {
                if (CountOf(PayloadCase.Event) < Capacity) return false;
                _items.RemoveAt(IndexOf(PayloadCase.Event));
                _droppedOther++;
                _items.Add(r);
                return true;
            }
            if (c != PayloadCase.Frame && c != PayloadCase.Stats && c != PayloadCase.Pong) return false;
            int i = IndexOf(c);
            if (i < 0) return false;
            for (; i >= 0; i = IndexOf(c))
            {
                Received old = _items[i];
                _items.RemoveAt(i);
                if (c == PayloadCase.Frame) { _dropped++; if (Recycle != null) Recycle(old.Envelope); }
                else _coalesced++;
            }
            _items.Add(r);
            return true;
        }

        private static void MergeRoster(Roster into, Roster newer)
        {
            foreach (PlayerProfile p in newer.Players)
            {
                int k = into.Players.FindIndex(q => q.PlayerId == p.PlayerId);
                if (k >= 0) into.Players[k] = p;
                else into.Players.Add(p);
            }
        }

        // full: drop the oldest frame, else the older of two Stats, else the oldest Pong, else the oldest Event
        private bool MakeRoom()
        {
            int i = IndexOf(PayloadCase.Frame);
            if (i >= 0)
            {
                Envelope e = _items[i].Envelope;
                _items.RemoveAt(i);
                _dropped++;
                if (Recycle != null) Recycle(e);
                return true;
            }
            if (CountOf(PayloadCase.Stats) > 1) { _items.RemoveAt(IndexOf(PayloadCase.Stats)); _coalesced++; return true; }
            foreach (PayloadCase c in DropOrder)
            {
                int k = IndexOf(c);
                if (k >= 0) { _items.RemoveAt(k); _droppedOther++; return true; }
            }
            return false;
        }

        private static readonly PayloadCase[] DropOrder = { PayloadCase.Pong, PayloadCase.Event };

        /// <summary>Take the oldest message; false when empty.</summary>
        public bool TryTake(out Received r)
        {
            lock (_lock)
            {
                _lastTakeUs = _clockUs();
                if (_items.Count == 0) { r = default(Received); return false; }
                r = _items[0];
                _items.RemoveAt(0);
                return true;
            }
        }

        public void Clear() { lock (_lock) _items.Clear(); }
    }
}
