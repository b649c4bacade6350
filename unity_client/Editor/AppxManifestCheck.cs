// Courtside.Editor (Unity 2022.3 LTS / Unity 6): after a UWP build, check the generated Package.appxmanifest.
using System.IO;
using UnityEditor;
using UnityEditor.Build;
using UnityEditor.Build.Reporting;
using UnityEngine;

namespace Courtside.Unity.EditorTools
{
    /// <summary>
    /// Unity writes Package.appxmanifest only when it creates the Visual Studio solution; capabilities changed
    /// later in Player Settings never reach an existing one. This check warns when the manifest in the build
    /// folder lacks the capabilities Courtside needs on HoloLens 2.
    /// </summary>
    public sealed class AppxManifestCheck : IPostprocessBuildWithReport
    {
        public int callbackOrder { get { return 100; } }

        private static readonly string[] Needed = { "internetClientServer", "privateNetworkClientServer" };

        public void OnPostprocessBuild(BuildReport report)
        {
            if (report.summary.platform != BuildTarget.WSAPlayer) return;
            string dir = report.summary.outputPath;
            string[] manifests = Directory.Exists(dir)
                ? Directory.GetFiles(dir, "Package.appxmanifest", SearchOption.AllDirectories)
                : new string[0];
            if (manifests.Length == 0)
            {
                Debug.LogWarning("Courtside: no Package.appxmanifest under " + dir + " to check");
                return;
            }
            foreach (string path in manifests)
            {
                string text = File.ReadAllText(path);
                foreach (string cap in Needed)
                    if (!text.Contains("\"" + cap + "\""))
                        Debug.LogError("Courtside: " + path + " lacks the capability " + cap + ". The manifest was generated " +
                                       "before it was enabled: add <Capability Name=\"" + cap + "\" /> to its <Capabilities> " +
                                       "or delete the build folder and build again.");
            }
        }
    }
}
