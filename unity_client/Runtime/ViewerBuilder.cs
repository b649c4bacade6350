// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>What <see cref="ViewerBuilder.Build"/> puts in a scene.</summary>
    public sealed class ViewerOptions
    {
        /// <summary>Prefabs and colours; null = capsules with the default settings.</summary>
        public AvatarConfig AvatarConfig;
        /// <summary>A headset viewer: add the XR viewer (seats, follow seat) beside the desktop camera.</summary>
        public bool Xr;
        /// <summary>The XR Origin's root; null = the XR viewer finds the XROrigin at run time.</summary>
        public Transform XrOrigin;
        /// <summary>AR: the court as a tabletop miniature placed on a real surface (AR Foundation), see-through.</summary>
        public bool Tabletop;
        /// <summary>See-through rendering (HoloLens 2 always; Quest 3 passthrough).</summary>
        public bool Passthrough;
    }

    /// <summary>The components of a complete viewer, built under one root (shared by the demo sample and the setup
    /// wizard): connection, input, selection, court root (court view + avatars), desktop camera, XR viewer, AR tabletop,
    /// stats panel, replay controls, connection panel.</summary>
    public static class ViewerBuilder
    {
        public sealed class Viewer
        {
            public CourtsideConnection Connection;
            public CourtsideInput Input;
            public PlayerSelection Selection;
            public Transform CourtRoot;
            public CourtView Court;
            public AvatarManager Avatars;
            public CameraModeController DesktopCamera;
            public XrViewer Xr;
            public ArTabletop Tabletop;
            public StatsPanel Stats;
            public ReplayControls Replay;
            public ConnectionPanel Panel;
        }

        private static T Child<T>(Transform parent, string name) where T : Component
        {
            var go = new GameObject(name);
            go.transform.SetParent(parent, false);
            return go.AddComponent<T>();
        }

        public static Viewer Build(GameObject root, ViewerOptions o)
        {
            var v = new Viewer();
            v.Connection = root.AddComponent<CourtsideConnection>();
            v.Connection.connectOnEnable = false;
            v.Input = root.AddComponent<CourtsideInput>();
            var courtRoot = new GameObject("Court Root");
            courtRoot.transform.SetParent(root.transform, false);
            v.CourtRoot = courtRoot.transform;
            v.Court = Child<CourtView>(v.CourtRoot, "Court");
            v.Court.connection = v.Connection;
            v.Avatars = Child<AvatarManager>(v.CourtRoot, "Players");
            v.Avatars.connection = v.Connection;
            if (o.AvatarConfig != null) v.Avatars.config = o.AvatarConfig;   // none: the manager's default (capsules)
            v.Avatars.courtRoot = v.Avatars.transform;
            v.Selection = root.AddComponent<PlayerSelection>();
            v.Selection.avatars = v.Avatars;
            v.DesktopCamera = root.AddComponent<CameraModeController>();
            v.DesktopCamera.avatars = v.Avatars;
            v.DesktopCamera.selection = v.Selection;
            v.DesktopCamera.input = v.Input;
            v.DesktopCamera.courtRoot = v.CourtRoot;
            if (Camera.main != null) v.DesktopCamera.cameraTransform = Camera.main.transform;
            if (o.Xr || o.XrOrigin != null)
            {
                v.Xr = root.AddComponent<XrViewer>();
                v.Xr.connection = v.Connection;
                v.Xr.selection = v.Selection;
                v.Xr.input = v.Input;
                v.Xr.origin = o.XrOrigin;
                v.Xr.courtRoot = v.CourtRoot;
            }
            if (o.Tabletop)
            {
                v.Tabletop = root.AddComponent<ArTabletop>();
                v.Tabletop.input = v.Input;
                v.Tabletop.courtRoot = v.CourtRoot;
                if (v.Xr != null) v.Xr.mode = XrViewMode.Tabletop;
            }
            if (o.Passthrough || o.Tabletop) root.AddComponent<PassthroughSetup>().court = v.Court;
            v.Stats = Child<StatsPanel>(root.transform, "Stats Panel");
            v.Stats.connection = v.Connection;
            v.Stats.selection = v.Selection;
            v.Replay = root.AddComponent<ReplayControls>();
            v.Replay.connection = v.Connection;
            v.Replay.input = v.Input;
            v.Panel = Child<ConnectionPanel>(root.transform, "Connection Panel");
            v.Panel.connection = v.Connection;
            return v;
        }
    }
}
