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
    /// The thread-safe bounded queue between the network task and the main thread. Past <see cref="Capacity"/>
    /// the oldest Frame is dropped (frames are full state: the next one makes a viewer whole); Hello, Snapshot,
    /// Stats, Events, Errors and Pongs are never dropped, so the queue only exceeds its capacity when it holds
    /// nothing but those. (NativeWebSocket's queue is unbounded: a backlog after focus loss, its issue #82.)
    /// </summary>
    public sealed class MessageQueue
    {
        public readonly int Capacity;
        private readonly LinkedList<Received> _items = new LinkedList<Received>();
        private readonly object _lock = new object();
        private long _dropped;

        public MessageQueue(int capacity)
        {
            if (capacity < 1) throw new ArgumentOutOfRangeException("capacity", "capacity must be at least 1");
            Capacity = capacity;
        }

        public int Count { get { lock (_lock) return _items.Count; } }

        /// <summary>Frames dropped so far because the queue was full.</summary>
        public long Dropped { get { lock (_lock) return _dropped; } }

        /// <summary>Append a message; returns false when a Frame had to be dropped to make room.</summary>
        public bool Add(Received r)
        {
            lock (_lock)
            {
                _items.AddLast(r);
                if (_items.Count <= Capacity) return true;
                for (LinkedListNode<Received> node = _items.First; node != null; node = node.Next)
                {
                    if (node.Value.Envelope != null && node.Value.Envelope.Payload == PayloadCase.Frame)
                    {
                        _items.Remove(node);
                        _dropped++;
                        return false;
                    }
                }
                return true;
            }
        }

        /// <summary>Take the oldest message; false when empty.</summary>
        public bool TryTake(out Received r)
        {
            lock (_lock)
            {
                if (_items.Count == 0) { r = default(Received); return false; }
                r = _items.First.Value;
                _items.RemoveFirst();
                return true;
            }
        }

        public void Clear() { lock (_lock) _items.Clear(); }
    }
}
