// Courtside.Editor (Unity 2022.3 LTS / Unity 6): the setup wizard: a viewer scene per target and the player
// settings each headset needs.
using Courtside.Unity;
using UnityEditor;
using UnityEditor.Build;
using UnityEngine;
using UnityEngine.Rendering;
#if COURTSIDE_CORE_UTILS
using Unity.XR.CoreUtils;
#endif
#if COURTSIDE_ARFOUNDATION
using UnityEngine.XR.ARFoundation;
using UnityEngine.XR.ARSubsystems;
#endif
#if COURTSIDE_INPUT_SYSTEM
using UnityEngine.InputSystem;
using UnityEngine.InputSystem.XR;
#endif
#if COURTSIDE_OPENXR
using UnityEngine.XR.OpenXR;
using UnityEngine.XR.OpenXR.Features;
#endif

namespace Courtside.Unity.EditorTools
{
    /// <summary>The targets the wizard knows.</summary>
    public enum SetupTarget { Desktop = 0, Quest3 = 1, HoloLens2 = 2 }

    public static class CourtsideSetup
    {
        [MenuItem("Courtside/Create Viewer/Desktop")]
        public static void CreateDesktop() { CreateViewer(SetupTarget.Desktop); }

        [MenuItem("Courtside/Create Viewer/Quest 3 (seats, follow seat, passthrough tabletop)")]
        public static void CreateQuest() { CreateViewer(SetupTarget.Quest3); }

        [MenuItem("Courtside/Create Viewer/HoloLens 2 (tabletop)")]
        public static void CreateHoloLens() { CreateViewer(SetupTarget.HoloLens2); }

        /// <summary>Build a complete viewer in the open scene for <paramref name="target"/> (XR Origin and AR session
        /// for the headsets when XR Core Utilities / AR Foundation are installed).</summary>
        public static GameObject CreateViewer(SetupTarget target)
        {
            var root = new GameObject("Courtside");
            Undo.RegisterCreatedObjectUndo(root, "Create Courtside viewer");
            Transform origin = target == SetupTarget.Desktop ? null : CreateXrOrigin(target == SetupTarget.HoloLens2);
            AvatarConfig config = null;
            string[] found = AssetDatabase.FindAssets("t:AvatarConfig");
            if (found.Length > 0) config = AssetDatabase.LoadAssetAtPath<AvatarConfig>(AssetDatabase.GUIDToAssetPath(found[0]));
            ViewerBuilder.Build(root, new ViewerOptions
            {
                AvatarConfig = config, Xr = target != SetupTarget.Desktop, XrOrigin = origin,
                Tabletop = target == SetupTarget.HoloLens2, Passthrough = target != SetupTarget.Desktop,
            });
            Selection.activeGameObject = root;
            Debug.Log("Courtside: " + target + " viewer created. Set the server address on 'Courtside > Courtside Connection' " +
                      "(or type it in the headset's connection panel); then Courtside > Apply Build Settings > " + target + ".");
            return root;
        }

        private static Transform CreateXrOrigin(bool tabletop)
        {
#if COURTSIDE_CORE_UTILS
            var go = new GameObject("XR Origin");
            Undo.RegisterCreatedObjectUndo(go, "Create XR Origin");
            var xr = go.AddComponent<XROrigin>();
            var offset = new GameObject("Camera Offset");
            offset.transform.SetParent(go.transform, false);
            Camera cam = Camera.main;
            if (cam == null) { cam = new GameObject("Main Camera").AddComponent<Camera>(); cam.gameObject.tag = "MainCamera"; }
            cam.transform.SetParent(offset.transform, false);
            cam.nearClipPlane = 0.05f;
#if COURTSIDE_INPUT_SYSTEM
            if (cam.GetComponent<TrackedPoseDriver>() == null)
            {
                var tpd = cam.gameObject.AddComponent<TrackedPoseDriver>();
                tpd.positionInput = new InputActionProperty(new InputAction("Head Position", binding: "<XRHMD>/centerEyePosition"));
                tpd.rotationInput = new InputActionProperty(new InputAction("Head Rotation", binding: "<XRHMD>/centerEyeRotation"));
            }
#endif
            xr.Origin = go;
            xr.Camera = cam;
            xr.CameraFloorOffsetObject = offset;
            xr.RequestedTrackingOriginMode = tabletop ? XROrigin.TrackingOriginMode.Device : XROrigin.TrackingOriginMode.Floor;
#if COURTSIDE_ARFOUNDATION
            new GameObject("AR Session").AddComponent<ARSession>();
            go.AddComponent<ARRaycastManager>();
            go.AddComponent<ARPlaneManager>().requestedDetectionMode = PlaneDetectionMode.Horizontal;
            go.AddComponent<ARAnchorManager>();
#endif
            return go.transform;
#else
            Debug.LogWarning("Courtside: install XR Core Utilities / XR Interaction Toolkit for an XR Origin; the viewer uses Camera.main");
            return null;
#endif
        }

        [MenuItem("Courtside/Apply Build Settings/Quest 3")]
        public static void ApplyQuest() { ApplyBuildSettings(SetupTarget.Quest3); }

        [MenuItem("Courtside/Apply Build Settings/HoloLens 2")]
        public static void ApplyHoloLens() { ApplyBuildSettings(SetupTarget.HoloLens2); }

        /// <summary>The player settings of docs/unity.md for a headset (what a script can set; the checklist there
        /// lists the rest: XR Plug-in Management's OpenXR loader and the project validation).</summary>
        public static void ApplyBuildSettings(SetupTarget target)
        {
            PlayerSettings.colorSpace = ColorSpace.Linear;
            if (target == SetupTarget.Quest3)
            {
                PlayerSettings.SetUseDefaultGraphicsAPIs(BuildTarget.Android, false);
                PlayerSettings.SetGraphicsAPIs(BuildTarget.Android, new[] { GraphicsDeviceType.Vulkan });
                PlayerSettings.SetScriptingBackend(NamedBuildTarget.Android, ScriptingImplementation.IL2CPP);
                PlayerSettings.Android.targetArchitectures = AndroidArchitecture.ARM64;
                PlayerSettings.Android.minSdkVersion = AndroidSdkVersions.AndroidApiLevel29;
                // Quest (Android): the INTERNET permission (Meta's "Force Remove Internet Permission" must stay off)
                PlayerSettings.Android.forceInternetPermission = true;
            }
            else if (target == SetupTarget.HoloLens2)
            {
                PlayerSettings.SetUseDefaultGraphicsAPIs(BuildTarget.WSAPlayer, false);
                PlayerSettings.SetGraphicsAPIs(BuildTarget.WSAPlayer, new[] { GraphicsDeviceType.Direct3D11 });
                PlayerSettings.SetScriptingBackend(NamedBuildTarget.WindowsStoreApps, ScriptingImplementation.IL2CPP);
                EditorUserBuildSettings.wsaArchitecture = "ARM64";
                // without PrivateNetworkClientServer UWP blocks connections to LAN addresses; SpatialPerception: planes, anchors
                PlayerSettings.WSA.SetCapability(PlayerSettings.WSACapability.InternetClient, true);
                PlayerSettings.WSA.SetCapability(PlayerSettings.WSACapability.InternetClientServer, true);
                PlayerSettings.WSA.SetCapability(PlayerSettings.WSACapability.PrivateNetworkClientServer, true);
                PlayerSettings.WSA.SetCapability(PlayerSettings.WSACapability.SpatialPerception, true);
            }
            string xr = ApplyOpenXr(target);
            Debug.Log("Courtside: " + target + " settings applied: linear colour, IL2CPP, ARM64" +
                      (target == SetupTarget.Quest3 ? ", Vulkan, min API 29, INTERNET" : ", D3D11, UWP capabilities") + ". " + xr +
                      " Then run Project Settings > XR Plug-in Management > Project Validation and fix what it lists.");
        }

        private static string ApplyOpenXr(SetupTarget target)
        {
#if COURTSIDE_OPENXR
            BuildTargetGroup group = target == SetupTarget.Quest3 ? BuildTargetGroup.Android : BuildTargetGroup.WSA;
            OpenXRSettings s = OpenXRSettings.GetSettingsForBuildTargetGroup(group);
            if (s == null) return "OpenXR is not enabled for " + group + " in XR Plug-in Management: enable it, then apply again.";
            s.renderMode = OpenXRSettings.RenderMode.SinglePassInstanced;
            if (target == SetupTarget.HoloLens2) s.depthSubmissionMode = OpenXRSettings.DepthSubmissionMode.Depth16Bit;
            // the vendor feature (Meta Quest support / HoloLens) by type name: no compile-time dependency on those packages
            string want = target == SetupTarget.Quest3 ? "MetaQuest" : "HoloLens";
            string enabled = "";
            foreach (OpenXRFeature f in s.GetFeatures())
                if (f.GetType().Name.IndexOf(want, System.StringComparison.OrdinalIgnoreCase) >= 0) { f.enabled = true; enabled += f.GetType().Name + " "; }
            EditorUtility.SetDirty(s);
            return "OpenXR: single-pass instanced" + (target == SetupTarget.HoloLens2 ? ", 16-bit depth submission" : "") +
                   (enabled.Length > 0 ? ", enabled " + enabled.Trim() + "." : ", no " + want + " feature found: install its package.");
#else
            return "OpenXR (com.unity.xr.openxr) is not installed: the stereo mode and depth submission are not set.";
#endif
        }
    }
}
