// NOT the packages. Signature stand-ins (no behaviour) for the members of com.unity.inputsystem 1.7,
// com.unity.xr.core-utils 2.2, com.unity.xr.arfoundation 5.1, com.unity.xr.openxr 1.10 and com.unity.textmeshpro
// 3.0 that Runtime/ and Editor/ use, written from those packages' public C# sources, so that the package-dependent
// code paths (COURTSIDE_* defines) compile here too. Nothing here behaves like the packages, except that a test
// can script ARRaycastManager.Raycast's hits (StandIn.ARFoundationStandIn) to run the AR placement glue.
using System;
using System.Collections.Generic;

namespace UnityEngine.InputSystem
{
    public enum InputActionType { Value = 0, Button = 1, PassThrough = 2 }
    public class InputActionAsset : ScriptableObject { public InputActionMap FindActionMap(string nameOrId, bool throwIfNotFound = false) { return null; } }
    public sealed class InputActionMap
    {
        public InputActionMap(string name = null) { }
        public InputAction FindAction(string nameOrId, bool throwIfNotFound = false) { return null; }
        public void Enable() { }
        public void Disable() { }
    }
    public sealed class InputAction
    {
        public InputAction(string name = null, InputActionType type = default(InputActionType), string binding = null,
                           string interactions = null, string processors = null, string expectedControlType = null) { }
        public bool WasPressedThisFrame() { return false; }
        public bool IsPressed() { return false; }
        public TValue ReadValue<TValue>() where TValue : struct { return default(TValue); }
        public void Enable() { }
    }
    public struct InputActionProperty { public InputActionProperty(InputAction action) { } }
    public static class InputActionSetupExtensions
    {
        public static InputAction AddAction(this InputActionMap map, string name, InputActionType type = default(InputActionType),
            string binding = null, string interactions = null, string processors = null, string groups = null,
            string expectedControlLayout = null) { return new InputAction(name, type); }
        public static BindingSyntax AddBinding(this InputAction action, string path, string interactions = null,
            string processors = null, string groups = null) { return new BindingSyntax(); }
        public static CompositeSyntax AddCompositeBinding(this InputAction action, string composite, string interactions = null,
            string processors = null) { return new CompositeSyntax(); }
        public struct BindingSyntax { }
        public struct CompositeSyntax { public CompositeSyntax With(string name, string binding, string groups = null, string processors = null) { return this; } }
    }
}

namespace UnityEngine.InputSystem.XR
{
    public class TrackedPoseDriver : MonoBehaviour { public InputActionProperty positionInput { get; set; } public InputActionProperty rotationInput { get; set; } }
}

namespace Unity.XR.CoreUtils
{
    using UnityEngine;
    public class XROrigin : MonoBehaviour
    {
        public enum TrackingOriginMode { NotSpecified, Device, Floor }
        public Camera Camera { get; set; }
        public GameObject Origin { get; set; }
        public GameObject CameraFloorOffsetObject { get; set; }
        public TrackingOriginMode RequestedTrackingOriginMode { get; set; }
    }
}

namespace UnityEngine.XR.ARSubsystems
{
    [Flags] public enum TrackableType { None = 0, PlaneWithinPolygon = 1, PlaneWithinBounds = 2, PlaneWithinInfinity = 4, FeaturePoint = 32, Planes = 7, All = 255 }
    [Flags] public enum PlaneDetectionMode { None = 0, Horizontal = 1, Vertical = 2 }
}

namespace UnityEngine.XR.ARFoundation
{
    using UnityEngine.XR.ARSubsystems;
    public struct ARRaycastHit
    {
        internal Pose Pose;
        public Pose pose { get { return Pose; } }
        public float distance { get { return 0f; } }
    }
    public class ARRaycastManager : MonoBehaviour
    {
        public bool Raycast(Ray ray, List<ARRaycastHit> hitResults, TrackableType trackableTypes = TrackableType.All)
        {
            hitResults.Clear();
            Pose? p = StandIn.ARFoundationStandIn.Raycast != null ? StandIn.ARFoundationStandIn.Raycast(ray) : null;
            if (p == null) return false;
            hitResults.Add(new ARRaycastHit { Pose = p.Value });
            return true;
        }
    }
    public class ARPlaneManager : MonoBehaviour { public PlaneDetectionMode requestedDetectionMode { get; set; } }
    public class ARAnchorManager : MonoBehaviour { }
    public class ARAnchor : MonoBehaviour { }
    public class ARSession : MonoBehaviour { }
    public class ARCameraManager : MonoBehaviour { }
}

namespace StandIn
{
    /// <summary>Test hook (not an AR Foundation API): what ARRaycastManager.Raycast hits for a ray (null = nothing).</summary>
    public static class ARFoundationStandIn { public static System.Func<UnityEngine.Ray, UnityEngine.Pose?> Raycast; }
}

namespace UnityEngine.XR.OpenXR.Features
{
    public abstract class OpenXRFeature : ScriptableObject { public bool enabled { get; set; } }
}

namespace UnityEngine.XR.OpenXR
{
    using UnityEngine.XR.OpenXR.Features;
    public class OpenXRSettings : ScriptableObject
    {
        public enum RenderMode { MultiPass = 0, SinglePassInstanced = 1 }
        public enum DepthSubmissionMode { None = 0, Depth16Bit = 1, Depth24Bit = 2 }
        public RenderMode renderMode { get; set; }
        public DepthSubmissionMode depthSubmissionMode { get; set; }
        public OpenXRFeature[] GetFeatures() { return new OpenXRFeature[0]; }
#if UNITY_EDITOR_STANDIN
        public static OpenXRSettings GetSettingsForBuildTargetGroup(UnityEditor.BuildTargetGroup group) { return null; }
#endif
    }
}

namespace TMPro
{
    using UnityEngine;
    public enum TextAlignmentOptions { TopLeft = 257, Center = 514, BottomLeft = 1025 }
    public class TextMeshPro : Component
    {
        public float fontSize { get; set; }
        public TextAlignmentOptions alignment { get; set; }
        public bool enableWordWrapping { get; set; }
        public string text { get; set; }
        public Color color { get; set; }
    }
}
