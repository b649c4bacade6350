// Unity Test Framework play-mode tests of the MonoBehaviour logic (run in Unity: Window > General > Test Runner;
// run under mono through the UnityEngine stand-in by `unity_client/Tests/run.sh runtime`).
using System.Collections;
using Courtside.Core;
using Courtside.Core.Wire;
using Courtside.Unity;
using NUnit.Framework;
using UnityEngine;
using UnityEngine.TestTools;

namespace Courtside.Tests
{
    public sealed class CourtsideRuntimeTests
    {
        private GameObject _root;

        [TearDown]
        public void TearDown() { if (_root != null) Object.Destroy(_root); }

        /// <summary>A standing player at <paramref name="x"/> (Unity metres) with a pose.</summary>
        public static PlayerState Posed(int id, float x, PoseState state = PoseState.Unspecified)
        {
            var s = new PlayerState { Id = id, Position = new Vec3(x, 0f, 0f), PoseState = state };
            Vec3[] j = s.PoseBuffer(15);
            float[] y = { 1.5f, 1.62f, 0.95f, 1.45f, 1.17f, 0.92f, 0.93f, 0.5f, 0.08f, 1.45f, 1.18f, 0.95f, 0.93f, 0.5f, 0.08f };
            float[] z = { 0f, 0.1f, 0f, 0.2f, 0.25f, 0.26f, 0.1f, 0.11f, 0.11f, -0.2f, -0.25f, -0.24f, -0.1f, -0.11f, -0.11f };
            for (int i = 0; i < 15; i++) j[i] = new Vec3(x + z[i], y[i], 0.02f * i);
            return s;
        }

        private static void Feed(JitterBuffer buffer, int players)
        {
            long now = MonotonicClock.NowUs();
            for (int k = -10; k <= 40; k++)
            {
                PlayerFrame f = buffer.RentFrame();
                f.FrameId = 100 + k;
                f.CaptureUs = now + k * 100000L;
                for (int p = 1; p <= players; p++) f.Players[p] = Posed(p, p + 0.01f * k);
                buffer.Add(f);
            }
        }

        [UnityTest]
        public IEnumerator ViewerWithoutConfigDrawsCapsules()
        {
            _root = new GameObject("Courtside");
            ViewerBuilder.Viewer v = ViewerBuilder.Build(_root, new ViewerOptions());
            v.Connection.serverUrl = "ws://127.0.0.1:9/";   // nothing listens: frames come from this test
            v.Connection.rememberServer = false;
            v.Connection.Connect();
            yield return null;
            Assert.IsNotNull(v.Connection.Buffer, "connected (a jitter buffer exists)");
            Feed(v.Connection.Buffer, 3);
            for (int i = 0; i < 5; i++) yield return null;
            Assert.IsNull(v.Avatars.config, "no config assigned");
            Assert.IsNotNull(v.Avatars.Config, "the manager's default config is used");
            Assert.AreEqual(3, v.Avatars.Avatars.Count, "one avatar per player");
            foreach (PlayerAvatar a in v.Avatars.Avatars.Values)
            {
                Assert.IsTrue(a.IsCapsules, "no prefab: capsules");
                Assert.IsTrue(a.HasState, "posed this frame");
                Assert.AreEqual(1f, a.PoseAlpha, 1e-6f, "estimated: opaque");
            }
            v.Connection.Disconnect();
        }

        private AvatarManager Manager(out CourtsideConnection connection, AvatarConfig config)
        {
            _root = new GameObject("Courtside");
            connection = _root.AddComponent<CourtsideConnection>();
            connection.connectOnEnable = false;   // never connected: Players is this test's to fill
            var players = new GameObject("Players");
            players.transform.SetParent(_root.transform, false);
            AvatarManager m = players.AddComponent<AvatarManager>();
            m.connection = connection;
            m.config = config;
            return m;
        }

        [UnityTest]
        public IEnumerator AvatarsArePooledOnIdChurnAndShareMaterials()
        {
            var config = ScriptableObject.CreateInstance<AvatarConfig>();
            config.removeAfterSeconds = 0f;
            config.capsuleMaterial = new Material((Shader)null);
            CourtsideConnection c;
            AvatarManager m = Manager(out c, config);
            for (int p = 1; p <= 3; p++) c.Players[p] = Posed(p, p);
            yield return null;
            Assert.AreEqual(3, m.Created, "three avatars made");
            c.Players.Clear();
            for (int p = 4; p <= 6; p++) c.Players[p] = Posed(p, p);
            yield return null;   // 1..3 leave (pooled) after 4..6 took new avatars this frame
            c.Players.Clear();
            for (int p = 7; p <= 9; p++) c.Players[p] = Posed(p, p);
            yield return null;
            Assert.AreEqual(6, m.Created, "no new avatar once the pool holds enough");
            Assert.AreEqual(3, m.Reused, "7..9 reuse the avatars of 1..3");
            foreach (PlayerAvatar a in m.Avatars.Values)
                foreach (Renderer r in a.GetComponentsInChildren<Renderer>())
                {
                    if (r.GetComponent<TextMesh>() != null) continue;
                    Assert.AreSame(config.capsuleMaterial, r.sharedMaterial, "the shared material stays shared");
                    Assert.IsTrue(r.HasPropertyBlock(), "the colour is in a MaterialPropertyBlock");
                }
        }

        [UnityTest]
        public IEnumerator NotEstimatedKeepsTheLastPoseFaded()
        {
            CourtsideConnection c;
            AvatarManager m = Manager(out c, null);
            c.Players[1] = Posed(1, 2f);
            yield return null;
            PlayerAvatar a = m.Avatars[1];
            Assert.AreEqual(1f, a.PoseAlpha, 1e-6f, "estimated");
            c.Players[1] = new PlayerState { Id = 1, Position = new Vec3(3f, 0f, 0f), PoseState = PoseState.NotEstimated };
            yield return null;
            Assert.AreEqual(m.Config.fadedAlpha, a.PoseAlpha, 1e-6f, "not estimated: the last pose, faded");
            Assert.IsNotNull(a.Current.Joints, "the last good pose is kept");
            Assert.AreEqual(3f + 0f, a.Current.Joints[2].x, 1e-4f, "moved with the player (mid hip above the centre)");
            c.Players[1] = new PlayerState { Id = 1, Position = new Vec3(3f, 0f, 0f) };
            yield return null;
            Assert.AreEqual(0f, a.PoseAlpha, 1e-6f, "no pose in a v2 stream: none shown (one capsule)");
        }
    }
}
