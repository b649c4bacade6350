// Mono only, against the "full" build (every COURTSIDE_* package define): the AR tabletop glue of ArTabletop with
// scripted AR Foundation raycast hits — preview on a table, anchor on select, anchored while hits move, two-hand
// scale, full size on the floor and back. Nothing about real plane detection or anchors is tested here.
using System;
using Courtside.Core;
using Courtside.Core.Tests;
using Courtside.Unity;
using UnityEngine;
using UnityEngine.XR.ARFoundation;

namespace Courtside.StandIn.Tests
{
    public static class ArTabletopTests
    {
        public static int Main(string[] args) { return TestRunner.Run(typeof(ArTabletopTests).Assembly, args); }

        [Test]
        public static void TabletopPlacesAnchorsScalesAndGoesFullSize()
        {
            StandInEngine.Reset();
            var cam = new GameObject("Main Camera").AddComponent<Camera>();
            cam.transform.position = new Vector3(0f, 1.6f, 0f);
            Camera.main = cam;
            var table = new Pose(new Vector3(0f, 0.75f, 1f), Quaternion.identity);
            var floor = new Pose(new Vector3(0f, 0f, 0f), Quaternion.identity);
            Pose? hit = table;
            global::StandIn.ARFoundationStandIn.Raycast = ray => ray.direction.y < -0.9f ? floor : hit;
            var root = new GameObject("Courtside");
            ViewerBuilder.Viewer v = ViewerBuilder.Build(root, new ViewerOptions { Xr = true, Tabletop = true });
            v.Input.enabled = false;   // this test sets the input fields itself
            v.Tabletop.raycasts = new GameObject("XR Origin").AddComponent<ARRaycastManager>();
            Transform court = v.CourtRoot;
            StandInEngine.Tick(1f / 60f);
            Assert.Equal(PlacementState.Previewing, v.Tabletop.State, "a table: preview");
            Assert.True(court.gameObject.activeSelf, "the preview court is shown");
            Assert.Near(new Vec3(0f, 0.75f, 1f), court.position.ToCore(), 1e-4f, "on the table");
            Assert.Near(1.0 / 30, court.localScale.x, 1e-6, "a 1:30 miniature");
            hit = null;
            StandInEngine.Tick(1f / 60f);
            Assert.True(!court.gameObject.activeSelf && v.Tabletop.State == PlacementState.Scanning, "nothing hit: hidden");
            hit = table;
            StandInEngine.Tick(1f / 60f);
            v.Input.Select = true;
            StandInEngine.Tick(1f / 60f);
            v.Input.Select = false;
            Assert.Equal(PlacementState.Placed, v.Tabletop.State, "placed");
            ARAnchor anchor = UnityEngine.Object.FindFirstObjectByType<ARAnchor>();
            Assert.True(anchor != null && court.parent == anchor.transform, "the court hangs from an ARAnchor");
            hit = new Pose(new Vector3(3f, 0.7f, 2f), Quaternion.identity);
            for (int i = 0; i < 5; i++) StandInEngine.Tick(1f / 60f);
            Assert.Near(new Vec3(0f, 0.75f, 1f), court.position.ToCore(), 1e-4f, "anchored: new hits do not move it");
            v.Input.LeftHeld = v.Input.RightHeld = true;
            v.Input.LeftPosition = new Vector3(-0.1f, 1f, 0.6f); v.Input.RightPosition = new Vector3(0.1f, 1f, 0.6f);
            StandInEngine.Tick(1f / 60f);
            v.Input.LeftPosition = new Vector3(-0.2f, 1f, 0.6f); v.Input.RightPosition = new Vector3(0.2f, 1f, 0.6f);
            StandInEngine.Tick(1f / 60f);
            v.Input.LeftHeld = v.Input.RightHeld = false;
            Assert.Near(2.0 / 30, court.localScale.x, 1e-5, "hands twice as far apart: twice the scale");
            v.Input.Follow = true;
            StandInEngine.Tick(1f / 60f);
            v.Input.Follow = false;
            Assert.Near(1.0, court.localScale.x, 1e-6, "full size");
            Assert.Near(new Vec3(0f, 0f, 0f), court.position.ToCore(), 1e-4f, "on the floor under the user");
            int anchors = 0;
            foreach (GameObject g in StandInEngine.AllObjects()) if (g.GetComponent<ARAnchor>() != null) anchors++;
            Assert.Equal(1, anchors, "one anchor (the tabletop one removed)");
            v.Input.Follow = true;
            StandInEngine.Tick(1f / 60f);
            v.Input.Follow = false;
            Assert.True(UnityEngine.Object.FindFirstObjectByType<ARAnchor>() == null, "picked up: the anchor is gone");
            StandInEngine.Tick(1f / 60f);
            Assert.Equal(PlacementState.Previewing, v.Tabletop.State, "back to placing a tabletop");
            Assert.True(StandInEngine.Exceptions.Count == 0, "no message threw: " +
                (StandInEngine.Exceptions.Count > 0 ? StandInEngine.Exceptions[0].ToString() : ""));
        }
    }
}
