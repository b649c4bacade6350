// Courtside.Core: pure C# (7.x), no UnityEngine reference.
using System;

namespace Courtside.Core
{
    /// <summary>
    /// Estimates <c>offset = server clock - client clock</c> (microseconds) from Ping/Pong round trips, NTP style:
    /// for a ping sent at client time t0, answered with server time ts and received at t1,
    /// <c>offset = ts - (t0 + t1) / 2</c> with an error of at most half the round trip <c>t1 - t0</c>; of the
    /// last <see cref="Window"/> samples the one with the shortest round trip is used. Before any Pong, one-way
    /// samples (server send time vs client receive time) give <c>max(send - recv)</c>, which is low by the one-way
    /// network delay.
    /// </summary>
    public sealed class ClockOffset
    {
        /// <summary>Number of round-trip samples kept.</summary>
        public readonly int Window;
        private readonly long[] _offsets;
        private readonly long[] _rtts;
        private int _count;
        private int _next;
        private long _oneWayBest = long.MinValue;
        private int _oneWayCount;

        public ClockOffset(int window = 16)
        {
            if (window < 1) throw new ArgumentOutOfRangeException("window", "window must be at least 1");
            Window = window;
            _offsets = new long[window];
            _rtts = new long[window];
        }

        /// <summary>True once any sample (round trip or one-way) has been seen.</summary>
        public bool HasEstimate { get { return _count > 0 || _oneWayCount > 0; } }

        /// <summary>True once a Ping/Pong round trip has been seen.</summary>
        public bool HasRoundTrip { get { return _count > 0; } }

        /// <summary>Add a Ping/Pong sample. Returns false (and ignores it) when the round trip is negative.</summary>
        public bool AddRoundTrip(long clientSendUs, long serverUs, long clientRecvUs)
        {
            long rtt = clientRecvUs - clientSendUs;
            if (rtt < 0) return false;
            _offsets[_next] = serverUs - (clientSendUs + clientRecvUs) / 2;
            _rtts[_next] = rtt;
            _next = (_next + 1) % Window;
            if (_count < Window) _count++;
            return true;
        }

        /// <summary>
        /// Add a Pong that carries the server's receive and send times (NTP's four timestamps):
        /// <c>offset = ((serverRecv - clientSend) + (serverSend - clientRecv)) / 2</c>, round trip without the
        /// server's own processing time.
        /// </summary>
        public bool AddRoundTrip(long clientSendUs, long serverRecvUs, long serverSendUs, long clientRecvUs)
        {
            long hold = serverSendUs - serverRecvUs;
            if (serverRecvUs <= 0 || hold < 0) return AddRoundTrip(clientSendUs, serverSendUs, clientRecvUs);
            long rtt = (clientRecvUs - clientSendUs) - hold;
            if (rtt < 0) return false;
            _offsets[_next] = ((serverRecvUs - clientSendUs) + (serverSendUs - clientRecvUs)) / 2;
            _rtts[_next] = rtt;
            _next = (_next + 1) % Window;
            if (_count < Window) _count++;
            return true;
        }

        /// <summary>Add a one-way sample: a message the server sent at <paramref name="serverSendUs"/> arrived now.</summary>
        public void AddOneWay(long serverSendUs, long clientRecvUs)
        {
            if (serverSendUs <= 0) return;
            long cand = serverSendUs - clientRecvUs;
            if (cand > _oneWayBest) _oneWayBest = cand;
            _oneWayCount++;
        }

        /// <summary>The current estimate of server minus client time (µs); 0 when nothing is known.</summary>
        public long OffsetUs
        {
            get
            {
                if (_count == 0) return _oneWayCount > 0 ? _oneWayBest : 0L;
                int best = 0;
                for (int i = 1; i < _count; i++) if (_rtts[i] < _rtts[best]) best = i;
                return _offsets[best];
            }
        }

        /// <summary>Shortest round trip in the window (µs), or -1 without round trips.</summary>
        public long BestRoundTripUs
        {
            get
            {
                if (_count == 0) return -1;
                long b = long.MaxValue;
                for (int i = 0; i < _count; i++) b = Math.Min(b, _rtts[i]);
                return b;
            }
        }

        /// <summary>Client time to server time.</summary>
        public long ToServer(long clientUs) { return clientUs + OffsetUs; }

        public void Reset() { _count = 0; _next = 0; _oneWayBest = long.MinValue; _oneWayCount = 0; }
    }
}
