// Unity Test Framework edit-mode tests of the setup wizard (run in Unity's Test Runner; under mono through the
// UnityEngine / UnityEditor stand-ins by `unity_client/Tests/run.sh runtime`).
using Courtside.Unity;
using Courtside.Unity.EditorTools;
using NUnit.Framework;
using UnityEngine;

namespace Courtside.Tests.Editor
{
    public sealed class CourtsideEditorTests
    {
        [Test]
        public void DesktopViewerHasEveryPart()
        {
            GameObject root = CourtsideSetup.CreateViewer(SetupTarget.Desktop);
            try
            {
                Assert.IsNotNull(root.GetComponent<CourtsideConnection>(), "connection");
                Assert.IsNotNull(root.GetComponent<CourtsideInput>(), "input actions");
                Assert.IsNotNull(root.GetComponent<CameraModeController>(), "desktop spectator camera");
                Assert.IsNotNull(root.GetComponentInChildren<AvatarManager>(), "avatars");
                Assert.IsNotNull(root.GetComponentInChildren<CourtView>(), "court");
                Assert.IsNotNull(root.GetComponentInChildren<ConnectionPanel>(), "connection panel");
                Assert.IsNull(root.GetComponent<ArTabletop>(), "no AR on the desktop");
            }
            finally { Object.DestroyImmediate(root); }
        }

        [Test]
        public void HoloLensViewerIsATabletopWithPassthrough()
        {
            GameObject root = CourtsideSetup.CreateViewer(SetupTarget.HoloLens2);
            try
            {
                Assert.IsNotNull(root.GetComponent<ArTabletop>(), "tabletop placement");
                Assert.IsNotNull(root.GetComponent<PassthroughSetup>(), "see-through clear");
                XrViewer xr = root.GetComponent<XrViewer>();
                Assert.IsNotNull(xr, "XR viewer");
                Assert.AreEqual(XrViewMode.Tabletop, xr.mode, "the origin stays put in tabletop mode");
            }
            finally { Object.DestroyImmediate(root); }
        }
    }
}
