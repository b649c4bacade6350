// Courtside.Editor (Unity 2022.3 LTS / Unity 6): menu items that set up a scene and the device build settings.
using Courtside.Unity;
using UnityEditor;
using UnityEditor.Build;
using UnityEngine;

namespace Courtside.Unity.EditorTools
{
    public static class CourtsideSetup
    {
        /// <summary>Courtside > Create Viewer In Scene: connection, court, avatars, cameras, stats panel, replay controls.</summary>
        [MenuItem("Courtside/Create Viewer In Scene")]
        public static void CreateViewer()
        {
            var root = new GameObject("Courtside");
            Undo.RegisterCreatedObjectUndo(root, "Create Courtside viewer");
            var connection = root.AddComponent<CourtsideConnection>();
            var court = new GameObject("Court");
            court.transform.SetParent(root.transform, false);
            court.AddComponent<CourtView>().connection = connection;
            var players = new GameObject("Players");
            players.transform.SetParent(root.transform, false);
            var avatars = players.AddComponent<AvatarManager>();
            avatars.connection = connection;
            avatars.courtRoot = players.transform;
            string[] found = AssetDatabase.FindAssets("t:AvatarConfig");
            if (found.Length > 0) avatars.config = AssetDatabase.LoadAssetAtPath<AvatarConfig>(AssetDatabase.GUIDToAssetPath(found[0]));
            var cameras = root.AddComponent<CameraModeController>();
            cameras.avatars = avatars;
            cameras.courtRoot = players.transform;
            if (Camera.main != null) cameras.cameraTransform = Camera.main.transform;
            var panel = new GameObject("Stats Panel");
            panel.transform.SetParent(root.transform, false);
            var stats = panel.AddComponent<StatsPanel>();
            stats.connection = connection;
            stats.avatars = avatars;
            stats.cameras = cameras;
            root.AddComponent<ReplayControls>().connection = connection;
            Selection.activeGameObject = root;
            Debug.Log("Courtside: viewer created. Set the server URL on 'Courtside > Courtside Connection'; for a headset set " +
                      "'Camera Mode Controller > Xr Rig Root' to the XR Origin.");
        }

        /// <summary>Courtside > Apply Device Build Settings: the capabilities and permissions both headsets need.</summary>
        [MenuItem("Courtside/Apply Device Build Settings")]
        public static void ApplyDeviceSettings()
        {
            // HoloLens 2 (UWP): without PrivateNetworkClientServer UWP blocks connections to LAN addresses.
            PlayerSettings.WSA.SetCapability(PlayerSettings.WSACapability.InternetClient, true);
            PlayerSettings.WSA.SetCapability(PlayerSettings.WSACapability.InternetClientServer, true);
            PlayerSettings.WSA.SetCapability(PlayerSettings.WSACapability.PrivateNetworkClientServer, true);
            // Quest (Android): the INTERNET permission (Meta's "Force Remove Internet Permission" must stay off).
            PlayerSettings.Android.forceInternetPermission = true;
            // IL2CPP on both; link.xml in this package keeps Courtside.Core whole.
            PlayerSettings.SetScriptingBackend(NamedBuildTarget.WindowsStoreApps, ScriptingImplementation.IL2CPP);
            PlayerSettings.SetScriptingBackend(NamedBuildTarget.Android, ScriptingImplementation.IL2CPP);
            PlayerSettings.Android.targetArchitectures = AndroidArchitecture.ARM64;
            Debug.Log("Courtside: UWP capabilities InternetClient, InternetClientServer, PrivateNetworkClientServer on; " +
                      "Android internet permission forced; IL2CPP, ARM64. An already generated Visual Studio solution " +
                      "keeps its old Package.appxmanifest: delete the build folder or edit the manifest (see Documentation~).");
        }
    }
}
