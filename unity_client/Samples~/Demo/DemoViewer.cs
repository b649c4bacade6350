// Courtside demo (Unity 2022.3 LTS / Unity 6): put this on an empty GameObject in an empty scene (with a Main
// Camera, or an XR Origin on a headset) and press Play with `courtside serve --source sim --host 0.0.0.0` running.
using Courtside.Unity;
using UnityEngine;

namespace Courtside.Samples
{
    /// <summary>Builds the whole viewer at start-up: connection, court, avatars (capsules unless a config with a
    /// Humanoid prefab is assigned), camera modes, stats panel and replay controls.</summary>
    public sealed class DemoViewer : MonoBehaviour
    {
        [Tooltip("ws://<server address>:8765/ — on a headset use the PC's LAN address, not 127.0.0.1")]
        public string serverUrl = "ws://127.0.0.1:8765/";
        [Tooltip("Optional: Humanoid prefab, colours, smoothing")]
        public AvatarConfig avatarConfig;
        [Tooltip("On a headset: the XR Origin (its camera is moved by the camera modes)")]
        public Transform xrOrigin;

        private void Awake()
        {
            var connection = gameObject.AddComponent<CourtsideConnection>();
            connection.connectOnEnable = false;
            connection.serverUrl = serverUrl;

            var court = new GameObject("Court");
            court.transform.SetParent(transform, false);
            court.AddComponent<CourtView>().connection = connection;

            var players = new GameObject("Players");
            players.transform.SetParent(transform, false);
            var avatars = players.AddComponent<AvatarManager>();
            avatars.connection = connection;
            avatars.config = avatarConfig;
            avatars.courtRoot = players.transform;

            var cameras = gameObject.AddComponent<CameraModeController>();
            cameras.avatars = avatars;
            cameras.courtRoot = players.transform;
            cameras.xrRigRoot = xrOrigin;
            if (Camera.main != null) cameras.cameraTransform = Camera.main.transform;

            var panel = new GameObject("Stats Panel");
            panel.transform.SetParent(transform, false);
            var stats = panel.AddComponent<StatsPanel>();
            stats.connection = connection;
            stats.avatars = avatars;
            stats.cameras = cameras;

            gameObject.AddComponent<ReplayControls>().connection = connection;
            connection.Connect();   // (connectOnEnable is off, so Start does not connect a second time)
        }

        private void OnGUI()
        {
            var c = GetComponent<CourtsideConnection>();
            if (c == null) return;
            GUILayout.Label("Courtside " + c.State + (c.LastError != null ? " (" + c.LastError + ")" : "") +
                            "  players " + c.Players.Count + "  " + c.LastSample +
                            "  [Tab] camera mode  [N] next player  right-drag look  WASD/QE move");
        }
    }
}
