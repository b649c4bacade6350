// A console client built from Runtime/Core for the hung-server test against a real `courtside serve`
// (tests/unity/test_unity_live.py SIGSTOPs the server process and later SIGCONTs it):
//
//   mono HangWatch.exe ws://127.0.0.1:8765/ [timeout_s=60]
//
// Prints "PLAYING" once 20 frames arrived, then "STALLED <ms since the last message>" each time the receive
// watchdog turns the state to Stalled, and finally one JSON line once frames flow again on a new connection
// (exit 0), or after the timeout (exit 1).
using System;
using System.Globalization;
using System.Threading;
using Courtside.Core;
using Courtside.Core.Wire;

namespace Courtside.Core.Hang
{
    public static class HangWatch
    {
        public static int Main(string[] args)
        {
            if (args.Length < 1 || args[0] == "--help" || args[0] == "-h")
            {
                Console.WriteLine("usage: mono HangWatch.exe ws://HOST:PORT/ [timeout_s=60]");
                return args.Length < 1 ? 2 : 0;
            }
            int timeoutS = args.Length > 1 ? int.Parse(args[1], CultureInfo.InvariantCulture) : 60;
            var client = new StreamClient(new Uri(args[0]), new StreamClientOptions
            {
                PingIntervalMs = 500, StallReconnectMs = 1500, InitialBackoffMs = 200, ConnectTimeoutMs = 2000,
            });
            client.Start();
            long start = MonotonicClock.NowUs(), lastMsg = start;
            int frames = 0, framesAfter = 0;
            bool playing = false;
            ConnectionState was = ConnectionState.Idle;
            while (MonotonicClock.NowUs() - start < timeoutS * 1000000L)
            {
                client.Drain(r =>
                {
                    lastMsg = r.ClientRecvUs;
                    if (r.Envelope.Payload != PayloadCase.Frame) return;
                    frames++;
                    if (Interlocked.Read(ref client.StallReconnects) > 0 && Interlocked.Read(ref client.Connections) > 1) framesAfter++;
                });
                if (!playing && frames >= 20) { playing = true; Console.WriteLine("PLAYING"); Console.Out.Flush(); }
                ConnectionState s = client.State;
                if (s == ConnectionState.Stalled && was != ConnectionState.Stalled)
                {
                    Console.WriteLine("STALLED " + ((MonotonicClock.NowUs() - lastMsg) / 1000).ToString(CultureInfo.InvariantCulture));
                    Console.Out.Flush();
                }
                was = s;
                if (framesAfter >= 10) break;
                Thread.Sleep(5);
            }
            client.Stop();
            bool ok = framesAfter >= 10;
            Console.WriteLine("{\"frames\": " + frames + ", \"frames_after_reconnect\": " + framesAfter + ", \"stalls\": " + client.Stalls +
                              ", \"stall_reconnects\": " + client.StallReconnects + ", \"connections\": " + client.Connections +
                              ", \"attempts\": " + client.Attempts + ", \"last_error\": \"" + (client.LastError ?? "").Replace("\"", "'") + "\"}");
            return ok ? 0 : 1;
        }
    }
}
