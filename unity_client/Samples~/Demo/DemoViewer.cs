// Courtside demo (Unity 2022.3 LTS / Unity 6): put this on an empty GameObject in an empty scene (with a Main
// Camera, or an XR Origin on a headset) and press Play with `courtside serve --source sim --host 0.0.0.0` running.
using Courtside.Unity;
using UnityEngine;

namespace Courtside.Samples
{
    /// <summary>Builds the whole viewer at start-up (ViewerBuilder): connection, court, avatars (capsules unless a
    /// config with a Humanoid prefab is assigned), desktop camera modes, the XR viewer (seats, follow seat), optional AR
    /// tabletop placement, stats panel, replay controls and the connection panel; connects in Start.</summary>
    public sealed class DemoViewer : MonoBehaviour
    {
        [Tooltip("ws://<server address>:8765/ — on a headset use the PC's LAN address, not 127.0.0.1 (an address typed in the connection panel is remembered and wins)")]
        public string serverUrl = "ws://127.0.0.1:8765/";
        [Tooltip("Optional: Humanoid prefab, colours, smoothing; empty = capsules")]
        public AvatarConfig avatarConfig;
        [Tooltip("On a headset: the XR Origin (moved only by comfortable discrete steps); empty = found at run time")]
        public Transform xrOrigin;
        [Tooltip("AR: place the court as a miniature on a real table (AR Foundation), see-through")]
        public bool tabletop;

        /// <summary>The built viewer (after Awake).</summary>
        public ViewerBuilder.Viewer Viewer { get; private set; }

        private void Awake()
        {
            Viewer = ViewerBuilder.Build(gameObject, new ViewerOptions
            {
                AvatarConfig = avatarConfig, Xr = xrOrigin != null || UnityEngine.XR.XRSettings.enabled, XrOrigin = xrOrigin,
                Tabletop = tabletop, Passthrough = tabletop,
            });
        }

        private void Start()
        {
            CourtsideConnection c = Viewer.Connection;
            if (!(c.rememberServer && PlayerPrefs.HasKey(CourtsideConnection.ServerPrefKey))) c.serverUrl = serverUrl;
            c.Connect();   // (connectOnEnable is off, so the connection does not connect a second time)
        }
    }
}
