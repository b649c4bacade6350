// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using System.Collections.Generic;
using Courtside.Core;
using UnityEngine;
#if COURTSIDE_ARFOUNDATION
using UnityEngine.XR.ARFoundation;
using UnityEngine.XR.ARSubsystems;
#endif

namespace Courtside.Unity
{
    /// <summary>
    /// AR: the court as a miniature on a real table (Core's TabletopPlacement flow). Scanning: nothing found yet.
    /// Previewing: the court follows the surface hit of the gaze (HoloLens 2) or the right controller / hand ray
    /// (Quest 3) on horizontal planes found by AR Foundation (ARRaycastManager, TrackableType.PlaneWithinPolygon).
    /// Placed: a select (air tap, pinch, trigger) confirms; the court is parented to an ARAnchor (OpenXR spatial anchor
    /// on HoloLens 2, Meta's anchors on Quest 3) so it stays put while the user walks around it. Both hands held:
    /// scale and rotate. Holding select for <see cref="resetHoldS"/> s picks the court up again. The follow button
    /// (B / F) switches to full size on the floor under the user (on-court mode) and back. The XR Origin is never
    /// moved in this mode.
    /// </summary>
    [AddComponentMenu("Courtside/AR Tabletop")]
    public sealed class ArTabletop : MonoBehaviour
    {
        public CourtsideInput input;
        [Tooltip("The court root (court view and avatars under it); scaled and rotated here")]
        public Transform courtRoot;
        [Tooltip("The tracked head (XR camera); its gaze is the placement ray when no hand ray is given")]
        public Transform head;
        [Tooltip("Optional: a controller / hand ray origin (Quest); empty = the gaze")]
        public Transform rayOrigin;
        [Tooltip("Seconds select must be held to pick the court up again")]
        public float resetHoldS = 1.2f;
#if COURTSIDE_ARFOUNDATION
        public ARRaycastManager raycasts;
#endif
        public readonly TabletopPlacement Placement = new TabletopPlacement();
        private Transform _anchor;
        private float _held;
#if COURTSIDE_ARFOUNDATION
        private static readonly List<ARRaycastHit> Hits = new List<ARRaycastHit>();
#endif

        public PlacementState State { get { return Placement.State; } }

        private void Start()
        {
            if (head == null && Camera.main != null) head = Camera.main.transform;
#if COURTSIDE_ARFOUNDATION
            if (raycasts == null) raycasts = FindFirstObjectByType<ARRaycastManager>();
            if (raycasts == null) Debug.LogWarning("Courtside: AR Tabletop needs an ARRaycastManager on the XR Origin (and an ARPlaneManager)", this);
#else
            Debug.LogWarning("Courtside: AR Tabletop needs AR Foundation (com.unity.xr.arfoundation); the court stays at full size", this);
#endif
        }

        private void Update()
        {
            if (courtRoot == null || head == null || input == null) return;
            if (Placement.State != PlacementState.Placed) Preview();
            else Adjust();
            Apply();
        }

        private void Preview()
        {
#if COURTSIDE_ARFOUNDATION
            Transform ray = rayOrigin != null ? rayOrigin : head;
            bool hit = raycasts != null && raycasts.Raycast(new Ray(ray.position, ray.forward), Hits, TrackableType.PlaneWithinPolygon);
            Pose pose = hit ? Hits[0].pose : default(Pose);
            Placement.OnHit(hit, pose.position.ToCore(), (pose.rotation * Vector3.up).ToCore(), head.eulerAngles.y);
#endif
            courtRoot.gameObject.SetActive(Placement.State == PlacementState.Previewing);
            if (input.Select && Placement.Confirm()) Anchor();
        }

        private void Adjust()
        {
            if (input.Follow) { if (Placement.Scale >= 0.999f) PickUp(); else FullSize(); return; }
            if (input.LeftHeld && input.RightHeld) Placement.TwoHand(input.LeftPosition.ToCore(), input.RightPosition.ToCore());
            else Placement.EndGesture();
            _held = input.SelectHeld && !(input.LeftHeld && input.RightHeld) ? _held + Time.deltaTime : 0f;
            if (_held > resetHoldS) PickUp();
        }

        // a world-locked anchor where the court was confirmed; the court becomes its child
        private void Anchor()
        {
            var go = new GameObject("Court Anchor");
            go.transform.SetPositionAndRotation(Placement.Position.ToUnity(), Quaternion.identity);
#if COURTSIDE_ARFOUNDATION
            go.AddComponent<ARAnchor>();
#endif
            _anchor = go.transform;
            courtRoot.SetParent(_anchor, true);
            courtRoot.gameObject.SetActive(true);
        }

        /// <summary>Back to scanning: the anchor is removed and the court follows the ray again.</summary>
        public void PickUp()
        {
            _held = 0f;
            courtRoot.SetParent(null, true);
            if (_anchor != null) Destroy(_anchor.gameObject);
            _anchor = null;
            Placement.Reset();
        }

        /// <summary>On-court mode: the court at full size, centred on the floor under the user, anchored there.</summary>
        public void FullSize()
        {
            Placement.FullSize(FloorUnderHead().ToCore(), head.eulerAngles.y);
            if (_anchor != null) { courtRoot.SetParent(null, true); Destroy(_anchor.gameObject); _anchor = null; }
            Anchor();
        }

        // the floor below the head: a plane hit straight down, else 1.6 m below the eyes
        private Vector3 FloorUnderHead()
        {
            Vector3 p = head.position;
#if COURTSIDE_ARFOUNDATION
            if (raycasts != null && raycasts.Raycast(new Ray(p, Vector3.down), Hits, TrackableType.PlaneWithinPolygon))
                return Hits[0].pose.position;
#endif
            return new Vector3(p.x, p.y - 1.6f, p.z);
        }

        private void Apply()
        {
            float s = Placement.Scale;
            courtRoot.localScale = new Vector3(s, s, s);
            Quaternion yaw = Quaternion.Euler(0f, Placement.YawDeg, 0f);
            if (_anchor != null) { courtRoot.localPosition = Vector3.zero; courtRoot.localRotation = yaw; }
            else courtRoot.SetPositionAndRotation(Placement.Position.ToUnity(), yaw);
        }
    }
}
