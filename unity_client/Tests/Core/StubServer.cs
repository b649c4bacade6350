// A small WebSocket server on 127.0.0.1 for the tests (RFC 6455 server side, binary frames only): it sends a
// Hello and then frames at a fixed rate on every connection; a connection can be told to hang (stop sending,
// socket kept open), as a SIGSTOPped or deadlocked server does.
using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.IO;
using System.Net;
using System.Net.Sockets;
using System.Security.Cryptography;
using System.Text;
using System.Threading;

namespace Courtside.Core.Tests
{
    public sealed class StubServer : IDisposable
    {
        public readonly int Port;
        public readonly float RateHz;
        /// <summary>Connection number (1-based) that hangs after <see cref="HangAfterFrames"/> frames; 0 = none.</summary>
        public int HangConnection;
        public int HangAfterFrames = 10;
        /// <summary>Stopwatch milliseconds when the hanging connection sent its last frame (-1 before).</summary>
        public long HungAtMs = -1;
        public readonly Stopwatch Clock = Stopwatch.StartNew();
        private readonly TcpListener _listener;
        private readonly Thread _accept;
        private volatile bool _stop;
        private int _connections;
        private readonly List<TcpClient> _clients = new List<TcpClient>();

        public int Connections { get { return Volatile.Read(ref _connections); } }

        public StubServer(float rateHz = 10f)
        {
            RateHz = rateHz;
            _listener = new TcpListener(IPAddress.Loopback, 0);
            _listener.Start();
            Port = ((IPEndPoint)_listener.LocalEndpoint).Port;
            _accept = new Thread(AcceptLoop) { IsBackground = true, Name = "stub-accept" };
            _accept.Start();
        }

        public string Url { get { return "ws://127.0.0.1:" + Port + "/"; } }

        private void AcceptLoop()
        {
            while (!_stop)
            {
                TcpClient c;
                try { c = _listener.AcceptTcpClient(); }
                catch (Exception) { return; }
                lock (_clients) _clients.Add(c);
                int n = Interlocked.Increment(ref _connections);
                new Thread(() => Serve(c, n)) { IsBackground = true, Name = "stub-conn-" + n }.Start();
            }
        }

        private void Serve(TcpClient c, int n)
        {
            try
            {
                NetworkStream s = c.GetStream();
                if (!Handshake(s)) return;
                Send(s, TestStreams.Hello(RateHz));
                var period = TimeSpan.FromMilliseconds(1000.0 / RateHz);
                for (int k = 0; !_stop; k++)
                {
                    if (n == HangConnection && k >= HangAfterFrames)
                    {
                        if (HungAtMs < 0) HungAtMs = Clock.ElapsedMilliseconds;
                        Thread.Sleep(20);   // hung: nothing more is sent, the socket stays open
                        continue;
                    }
                    Send(s, TestStreams.Frame(k, 3));
                    Thread.Sleep(period);
                }
            }
            catch (IOException) { }
            catch (ObjectDisposedException) { }
            catch (SocketException) { }
        }

        private static bool Handshake(NetworkStream s)
        {
            var req = new StringBuilder();
            var one = new byte[1];
            while (!req.ToString().EndsWith("\r\n\r\n", StringComparison.Ordinal))
            {
                if (s.Read(one, 0, 1) != 1 || req.Length > 8192) return false;
                req.Append((char)one[0]);
            }
            string key = null;
            foreach (string line in req.ToString().Split(new[] { "\r\n" }, StringSplitOptions.RemoveEmptyEntries))
                if (line.StartsWith("Sec-WebSocket-Key:", StringComparison.OrdinalIgnoreCase)) key = line.Substring(18).Trim();
            if (key == null) return false;
            string accept;
            using (var sha = SHA1.Create())
                accept = Convert.ToBase64String(sha.ComputeHash(Encoding.ASCII.GetBytes(key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11")));
            byte[] resp = Encoding.ASCII.GetBytes("HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n" +
                                                  "Sec-WebSocket-Accept: " + accept + "\r\n\r\n");
            s.Write(resp, 0, resp.Length);
            return true;
        }

        private static void Send(NetworkStream s, byte[] payload)
        {
            var head = new List<byte> { 0x82 };
            if (payload.Length < 126) head.Add((byte)payload.Length);
            else if (payload.Length < 65536) { head.Add(126); head.Add((byte)(payload.Length >> 8)); head.Add((byte)payload.Length); }
            else
            {
                head.Add(127);
                for (int i = 7; i >= 0; i--) head.Add((byte)((long)payload.Length >> (8 * i)));
            }
            byte[] h = head.ToArray();
            s.Write(h, 0, h.Length);
            s.Write(payload, 0, payload.Length);
        }

        public void Dispose()
        {
            _stop = true;
            _listener.Stop();
            lock (_clients) foreach (TcpClient c in _clients) c.Close();
        }
    }
}
