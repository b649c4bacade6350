// Mono only: the MonoBehaviour logic through the UnityEngine stand-in. Runs the Unity Test Framework tests of
// Tests/Runtime and Tests/Editor (NUnit stand-in; one StandInEngine.Tick per `yield return null`) and the tests
// below, which need the test WebSocket server of the Core tests (StubServer): the demo sample with no config plays
// a live stream as capsules. Prints "N passed, N failed" (exit 1 when any failed).
using System;
using System.Collections;
using System.Collections.Generic;
using System.Diagnostics;
using System.Linq;
using System.Reflection;
using System.Threading;
using Courtside.Core;
using Courtside.Core.Tests;
using Courtside.Samples;
using Courtside.Unity;
using UnityEngine;

namespace Courtside.StandIn.Tests
{
    public static class StandInTests
    {
        public static int Main(string[] args)
        {
            string filter = args.Length > 1 && args[1].Length > 0 ? args[1] : null;
            int passed = 0, failed = 0;
            var asms = new[] { typeof(Courtside.Tests.CourtsideRuntimeTests).Assembly, typeof(Courtside.Tests.Editor.CourtsideEditorTests).Assembly };
            foreach (Assembly asm in asms)
                foreach (Type t in asm.GetTypes())
                    foreach (MethodInfo m in t.GetMethods(BindingFlags.Public | BindingFlags.Instance))
                    {
                        bool plain = m.GetCustomAttributes(typeof(NUnit.Framework.TestAttribute), false).Length > 0;
                        bool unity = m.GetCustomAttributes(typeof(UnityEngine.TestTools.UnityTestAttribute), false).Length > 0;
                        if (!plain && !unity) continue;
                        string name = t.Name + "." + m.Name;
                        if (filter != null && name.IndexOf(filter, StringComparison.OrdinalIgnoreCase) < 0) continue;
                        if (Report(name, RunNUnit(t, m, unity))) passed++; else failed++;
                    }
            foreach (MethodInfo m in typeof(StandInTests).GetMethods(BindingFlags.Public | BindingFlags.Static))
            {
                if (m.GetCustomAttributes(typeof(TestAttribute), false).Length == 0) continue;
                string name = "StandInTests." + m.Name;
                if (filter != null && name.IndexOf(filter, StringComparison.OrdinalIgnoreCase) < 0) continue;
                StandInEngine.Reset();
                UnityEngine.XR.XRSettings.isDeviceActive = false;
                Exception e = null;
                try { m.Invoke(null, null); } catch (TargetInvocationException x) { e = x.InnerException; }
                if (Report(name, e)) passed++; else failed++;
            }
            Console.WriteLine(passed + " passed, " + failed + " failed");
            return failed == 0 && passed > 0 ? 0 : 1;
        }

        private static bool Report(string name, Exception e)
        {
            if (e == null && StandInEngine.Exceptions.Count > 0) e = new Exception("a message threw: " + StandInEngine.Exceptions[0]);
            if (e == null && StandInEngine.Errors.Count > 0) e = new Exception("Debug.LogError: " + StandInEngine.Errors[0]);
            Console.WriteLine(e == null ? "PASS " + name : "FAIL " + name + ": " + e.GetType().Name + ": " + e.Message);
            return e == null;
        }

        private static Exception RunNUnit(Type t, MethodInfo m, bool unity)
        {
            StandInEngine.Reset();
            object o = Activator.CreateInstance(t);
            Func<string, MethodInfo> hook = a => t.GetMethods().FirstOrDefault(x => x.GetCustomAttributes(false).Any(y => y.GetType().Name == a));
            try
            {
                MethodInfo setUp = hook("SetUpAttribute");
                if (setUp != null) setUp.Invoke(o, null);
                object r = m.Invoke(o, null);
                if (unity)
                {
                    var it = (IEnumerator)r;
                    int frames = 0;
                    while (it.MoveNext())
                    {
                        if (++frames > 10000) throw new Exception("more than 10000 frames");
                        StandInEngine.Tick(1f / 60f);
                    }
                }
                return null;
            }
            catch (TargetInvocationException e) { return e.InnerException; }
            catch (Exception e) { return e; }
            finally
            {
                MethodInfo tearDown = hook("TearDownAttribute");
                try { if (tearDown != null) tearDown.Invoke(o, null); } catch (Exception) { }
            }
        }

        /// <summary>The documented "no config means capsules" path of the demo sample, against a live local stream.</summary>
        [Test]
        public static void DemoViewerWithNoConfigPlaysALiveStreamAsCapsules()
        {
            using (var server = new StubServer(10f))
            {
                var cam = new GameObject("Main Camera").AddComponent<Camera>();
                Camera.main = cam;
                var go = new GameObject("Demo");
                DemoViewer demo = go.AddComponent<DemoViewer>();   // Awake builds the viewer (no config assigned)
                demo.serverUrl = server.Url;                       // set before Start, as the inspector would
                ViewerBuilder.Viewer v = demo.Viewer;
                Core.Tests.Assert.True(v != null && v.Avatars != null, "the viewer was built in Awake");
                var sw = Stopwatch.StartNew();
                while (sw.ElapsedMilliseconds < 8000 && v.Avatars.Avatars.Count < 3)
                {
                    StandInEngine.Tick(1f / 60f);
                    Thread.Sleep(10);
                }
                for (int i = 0; i < 20; i++) { StandInEngine.Tick(1f / 60f); Thread.Sleep(10); }
                ConnectionState state = v.Connection.State;
                string panel = v.Panel.Status();
                v.Connection.Disconnect();
                Core.Tests.Assert.Equal(ConnectionState.Open, state, "connected to the stub server");
                Core.Tests.Assert.Equal(3, v.Avatars.Avatars.Count, "one avatar per streamed player");
                Core.Tests.Assert.True(v.Avatars.config == null && v.Avatars.Config != null, "no config: the default is used");
                foreach (PlayerAvatar a in v.Avatars.Avatars.Values)
                {
                    Core.Tests.Assert.True(a.IsCapsules, "capsules");
                    Core.Tests.Assert.True(a.HasState && a.Current.Joints != null, "posed from the stream");
                }
                Core.Tests.Assert.True(StandInEngine.Exceptions.Count == 0, "no message threw: " +
                    (StandInEngine.Exceptions.Count > 0 ? StandInEngine.Exceptions[0].ToString() : ""));
                Core.Tests.Assert.True(panel.Contains("Open") && panel.Contains(server.Url), "the connection panel shows the state: " + panel);
            }
        }

        /// <summary>The bug the issue names: assigning a null config after AddComponent must not break the capsule path.</summary>
        [Test]
        public static void AnAvatarManagerWhoseConfigIsSetToNullStillDraws()
        {
            var root = new GameObject("Courtside");
            var c = root.AddComponent<CourtsideConnection>();
            c.connectOnEnable = false;
            var m = new GameObject("Players").AddComponent<AvatarManager>();
            m.connection = c;
            m.config = null;   // what the old DemoViewer did after AddComponent had filled a default
            c.Players[5] = Courtside.Tests.CourtsideRuntimeTests.Posed(5, 1f);
            StandInEngine.Tick(1f / 60f);
            StandInEngine.Tick(1f / 60f);
            Core.Tests.Assert.True(StandInEngine.Exceptions.Count == 0, "no exception per frame: " +
                (StandInEngine.Exceptions.Count > 0 ? StandInEngine.Exceptions[0].Message : ""));
            Core.Tests.Assert.True(m.Avatars.ContainsKey(5) && m.Avatars[5].IsCapsules, "a capsule avatar");
        }

        /// <summary>The desktop camera leaves an XR rig alone while a headset is active (the XR viewer moves it).</summary>
        [Test]
        public static void DesktopCameraNeverMovesTheXrRig()
        {
            var root = new GameObject("Courtside");
            ViewerBuilder.Viewer v = ViewerBuilder.Build(root, new ViewerOptions { Xr = true });
            var cam = new GameObject("XR Camera");
            v.DesktopCamera.cameraTransform = cam.transform;
            cam.transform.position = new Vector3(0.3f, 1.6f, 0.2f);
            UnityEngine.XR.XRSettings.isDeviceActive = true;
            try
            {
                for (int i = 0; i < 30; i++) StandInEngine.Tick(1f / 90f);
                Vector3 p = cam.transform.position;
                Core.Tests.Assert.True(p.x == 0.3f && p.y == 1.6f && p.z == 0.2f, "the head pose is untouched: " + p);
            }
            finally { UnityEngine.XR.XRSettings.isDeviceActive = false; }
        }

        private static ViewerBuilder.Viewer XrScene(out Transform origin, out Transform head)
        {
            var o = new GameObject("XR Origin");
            var offset = new GameObject("Camera Offset");
            offset.transform.SetParent(o.transform, false);
            var cam = new GameObject("Main Camera").AddComponent<Camera>();
            cam.transform.SetParent(offset.transform, false);
            cam.transform.localPosition = new Vector3(0.4f, 1.6f, -0.3f);   // the tracked head, off the origin
            cam.transform.localRotation = Quaternion.Euler(0f, 30f, 0f);
            Camera.main = cam;
            var root = new GameObject("Courtside");
            ViewerBuilder.Viewer v = ViewerBuilder.Build(root, new ViewerOptions { Xr = true, XrOrigin = o.transform });
            v.Xr.head = cam.transform;
            UnityEngine.XR.XRSettings.isDeviceActive = true;   // a headset: the desktop camera keeps off the head
            origin = o.transform;
            head = cam.transform;
            return v;
        }

        /// <summary>A seat change is one fade teleport: the origin jumps once, at full black, and the head lands above
        /// the seat facing the court; otherwise the origin does not move.</summary>
        [Test]
        public static void XrSeatChangeIsOneFadeTeleport()
        {
            Transform origin, head;
            ViewerBuilder.Viewer v = XrScene(out origin, out head);
            StandInEngine.Tick(1f / 90f);   // Start
            v.Xr.GoToSeat(2);
            int jumps = 0;
            float maxFade = 0f;
            Vector3 last = origin.position;
            for (int i = 0; i < 90; i++)
            {
                StandInEngine.Tick(1f / 90f);
                if ((origin.position - last).magnitude > 1e-5f) { jumps++; Core.Tests.Assert.True(v.Xr.overlay.Fade >= 0.999f, "moved only while black"); }
                last = origin.position;
                maxFade = Math.Max(maxFade, v.Xr.overlay.Fade);
            }
            RigPose seat = v.Xr.Seats[2];
            Core.Tests.Assert.Equal(1, jumps, "one discrete step");
            Core.Tests.Assert.True(maxFade >= 0.999f && v.Xr.overlay.Fade == 0f, "faded out and back in");
            Core.Tests.Assert.Near(seat.Position.x, head.position.x, 1e-3, "head above the seat (x)");
            Core.Tests.Assert.Near(seat.Position.z, head.position.z, 1e-3, "head above the seat (z)");
            Core.Tests.Assert.Near(1.6, head.position.y, 1e-3, "head height kept");
            Core.Tests.Assert.Near(seat.YawDeg, head.eulerAngles.y, 1e-2, "facing the court");
        }

        /// <summary>The follow seat glides at most 1.5 m/s and never turns the origin (only the head turns).</summary>
        [Test]
        public static void XrFollowSeatIsBoundedAndNeverTurns()
        {
            Transform origin, head;
            ViewerBuilder.Viewer v = XrScene(out origin, out head);
            v.Connection.connectOnEnable = false;
            StandInEngine.Tick(1f / 90f);
            v.Connection.Players[9] = Courtside.Tests.CourtsideRuntimeTests.Posed(9, 3f);
            StandInEngine.Tick(1f / 90f);
            v.Selection.SelectedPlayer = 9;
            v.Xr.mode = XrViewMode.FollowSeat;
            float yaw0 = origin.eulerAngles.y, maxSpeed = 0f;
            Vector3 last = origin.position;
            for (int i = 0; i < 270; i++)
            {
                v.Connection.Players[9] = Courtside.Tests.CourtsideRuntimeTests.Posed(9, 3f + 4f * i / 90f);   // 4 m/s
                StandInEngine.Tick(1f / 90f);
                if (v.Xr.Teleport.Busy) { last = origin.position; continue; }
                maxSpeed = Math.Max(maxSpeed, (origin.position - last).magnitude * 90f);
                last = origin.position;
                Core.Tests.Assert.Near(yaw0, origin.eulerAngles.y, 1e-3, "the origin never turns");
            }
            Core.Tests.Assert.True(maxSpeed > 0.5f, "it follows: " + maxSpeed);
            Core.Tests.Assert.True(maxSpeed <= v.Xr.Follow.MaxSpeedMps + 0.01f, "bounded speed: " + maxSpeed + " m/s");
        }
    }
}
