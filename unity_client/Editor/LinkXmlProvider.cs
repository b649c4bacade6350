// Courtside.Editor (Unity 2022.3 LTS / Unity 6): hand the package's link.xml to the Unity linker.
using System.IO;
using UnityEditor.Build;
using UnityEditor.Build.Reporting;
using UnityEditor.UnityLinker;
using UnityEngine;

namespace Courtside.Unity.EditorTools
{
    /// <summary>
    /// Unity does not read link.xml files inside UPM packages; IUnityLinkerProcessor can add one per build.
    /// This returns Runtime/link.xml of this package (IL2CPP builds for HoloLens 2 and Quest).
    /// </summary>
    public sealed class LinkXmlProvider : IUnityLinkerProcessor
    {
        public int callbackOrder { get { return 0; } }

        public string GenerateAdditionalLinkXmlFile(BuildReport report, UnityLinkerBuildPipelineData data)
        {
            var info = UnityEditor.PackageManager.PackageInfo.FindForAssembly(typeof(LinkXmlProvider).Assembly);
            string root = info != null ? info.resolvedPath : null;
            string path = root != null ? Path.Combine(root, "Runtime", "link.xml") : null;
            if (path == null || !File.Exists(path))
            {
                Debug.LogWarning("Courtside: package link.xml not found (" + path + "); copy Runtime/link.xml into Assets/");
                return null;
            }
            return Path.GetFullPath(path);
        }

        // Unity 2021.1 and older declare these too (obsolete since); plain methods keep both compiling.
        public void OnBeforeRun(BuildReport report, UnityLinkerBuildPipelineData data) { }
        public void OnAfterRun(BuildReport report, UnityLinkerBuildPipelineData data) { }
    }
}
