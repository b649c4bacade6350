// NOT UnityEditor. Signature stand-ins (no behaviour) for the UnityEditor members Editor/ uses (Unity 2022.3),
// compile-only: so that Editor/ is compiled here and a typo cannot hide.
using System;
using UnityEngine;
using UnityEngine.Rendering;

namespace UnityEditor
{
    [AttributeUsage(AttributeTargets.Method)] public sealed class MenuItem : Attribute { public MenuItem(string itemName) { } }
    public static class Undo { public static void RegisterCreatedObjectUndo(UnityEngine.Object o, string name) { } }
    public static class Selection { public static GameObject activeGameObject { get; set; } }
    public static class EditorUtility { public static void SetDirty(UnityEngine.Object o) { } }
    public static class AssetDatabase
    {
        public static string[] FindAssets(string filter) { return new string[0]; }
        public static string GUIDToAssetPath(string guid) { return ""; }
        public static T LoadAssetAtPath<T>(string path) where T : UnityEngine.Object { return null; }
    }
    public enum BuildTarget { StandaloneWindows64 = 19, Android = 13, WSAPlayer = 21 }
    public enum BuildTargetGroup { Standalone = 1, Android = 7, WSA = 14 }
    public enum ScriptingImplementation { Mono2x = 0, IL2CPP = 1 }
    [Flags] public enum AndroidArchitecture { None = 0, ARMv7 = 1, ARM64 = 2 }
    public enum AndroidSdkVersions { AndroidApiLevelAuto = 0, AndroidApiLevel29 = 29, AndroidApiLevel32 = 32 }
    public static class EditorUserBuildSettings { public static string wsaArchitecture { get; set; } }
    public static class PlayerSettings
    {
        public static ColorSpace colorSpace { get; set; }
        public static void SetUseDefaultGraphicsAPIs(BuildTarget t, bool v) { }
        public static void SetGraphicsAPIs(BuildTarget t, GraphicsDeviceType[] apis) { }
        public static void SetScriptingBackend(Build.NamedBuildTarget t, ScriptingImplementation s) { }
        public enum WSACapability { InternetClient = 1, InternetClientServer = 2, PrivateNetworkClientServer = 4, SpatialPerception = 20 }
        public static class WSA { public static void SetCapability(WSACapability c, bool enabled) { } }
        public static class Android
        {
            public static AndroidArchitecture targetArchitectures { get; set; }
            public static AndroidSdkVersions minSdkVersion { get; set; }
            public static bool forceInternetPermission { get; set; }
        }
    }
}

namespace UnityEditor.Build
{
    public struct NamedBuildTarget
    {
        public static readonly NamedBuildTarget Android = new NamedBuildTarget();
        public static readonly NamedBuildTarget WindowsStoreApps = new NamedBuildTarget();
        public static readonly NamedBuildTarget Standalone = new NamedBuildTarget();
    }
    public interface IOrderedCallback { int callbackOrder { get; } }
    public interface IPostprocessBuildWithReport : IOrderedCallback { void OnPostprocessBuild(Reporting.BuildReport report); }
    public interface IUnityLinkerProcessor : IOrderedCallback
    {
        string GenerateAdditionalLinkXmlFile(Reporting.BuildReport report, UnityLinker.UnityLinkerBuildPipelineData data);
    }
}

namespace UnityEditor.Build.Reporting
{
    public sealed class BuildSummary { public BuildTarget platform { get; set; } public string outputPath { get; set; } }
    public sealed class BuildReport : UnityEngine.Object { public BuildSummary summary { get; set; } }
}

namespace UnityEditor.UnityLinker { public sealed class UnityLinkerBuildPipelineData { } }

namespace UnityEditor.PackageManager
{
    public sealed class PackageInfo { public string resolvedPath { get; set; } public static PackageInfo FindForAssembly(System.Reflection.Assembly a) { return null; } }
}
