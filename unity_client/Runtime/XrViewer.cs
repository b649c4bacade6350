// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using System.Collections.Generic;
using Courtside.Core;
using Courtside.Core.Wire;
using UnityEngine;
#if COURTSIDE_CORE_UTILS
using Unity.XR.CoreUtils;
#endif

namespace Courtside.Unity
{
    /// <summary>How the XR viewer places the user.</summary>
    public enum XrViewMode { Seats = 0, FollowSeat = 1, Tabletop = 2 }

    /// <summary>
    /// XR viewing the platform's way: the XR Origin is moved only by discrete, comfortable steps and never against
    /// head tracking (the head's own motion is never cancelled or driven).
    /// Seats: fade-teleports between seats around the court (sidelines, baselines, a raised stand, centre court);
    /// a snap turn of <see cref="snapTurnDeg"/> on the right stick. FollowSeat: a seat that follows the selected
    /// player at a fixed world offset, gliding at most 1.5 m/s with a vignette (Core's FollowSeat), fade-teleporting
    /// when it falls more than 6 m behind; the view never turns. Tabletop: the origin stays put; the court is a
    /// miniature placed on a real table (<see cref="ArTabletop"/>).
    /// </summary>
    [AddComponentMenu("Courtside/XR Viewer")]
    public sealed class XrViewer : MonoBehaviour
    {
        public CourtsideConnection connection;
        public PlayerSelection selection;
        public CourtsideInput input;
        [Tooltip("The XR Origin's root transform; empty = the XROrigin in the scene")]
        public Transform origin;
        [Tooltip("The tracked head (the XR camera); empty = the XROrigin's camera / Camera.main")]
        public Transform head;
        [Tooltip("The court origin (avatars' parent); empty = world origin")]
        public Transform courtRoot;
        public ComfortOverlay overlay;
        public XrViewMode mode = XrViewMode.Seats;
        [Tooltip("Snap turn step (degrees)")]
        public float snapTurnDeg = 45f;
        [Tooltip("A seat above the stands: floor height of the raised seat (m)")]
        public float standHeightM = 3f;

        /// <summary>The seats (court-root space: floor point and facing yaw), rebuilt from each Hello's court size.</summary>
        public readonly List<RigPose> Seats = new List<RigPose>();
        public int SeatIndex { get; private set; }
        public readonly FadeTeleport Teleport = new FadeTeleport();
        public readonly FollowSeat Follow = new FollowSeat();
        private bool _subscribed;

        private void Start()
        {
#if COURTSIDE_CORE_UTILS
            if (origin == null || head == null)
            {
                XROrigin xr = FindFirstObjectByType<XROrigin>();
                if (xr != null)
                {
                    if (origin == null) origin = xr.Origin != null ? xr.Origin.transform : xr.transform;
                    if (head == null && xr.Camera != null) head = xr.Camera.transform;
                }
            }
#endif
            if (head == null && Camera.main != null) head = Camera.main.transform;
            if (overlay == null && head != null)
            {
                overlay = head.GetComponent<ComfortOverlay>();
                if (overlay == null) overlay = head.gameObject.AddComponent<ComfortOverlay>();
            }
            BuildSeats(28f, 15f);
            if (connection != null && !_subscribed) { connection.HelloReceived += OnHello; _subscribed = true; }
        }

        private void OnDestroy() { if (_subscribed && connection != null) connection.HelloReceived -= OnHello; }

        private bool _seated;

        // the court's size gives the seats; the first Hello puts the user in the first seat (one fade teleport)
        private void OnHello(Hello h)
        {
            if (h.Court != null && h.Court.LengthM > 1f && h.Court.WidthM > 1f) BuildSeats(h.Court.LengthM, h.Court.WidthM);
            if (!_seated && mode == XrViewMode.Seats && origin != null && head != null) { _seated = true; GoToSeat(0); }
        }

        /// <summary>Seats around a court of <paramref name="lengthM"/> x <paramref name="widthM"/>, each facing the centre.</summary>
        public void BuildSeats(float lengthM, float widthM)
        {
            Seats.Clear();
            float hl = lengthM * 0.5f, hw = widthM * 0.5f;
            // Unity: court x = Unity x, court y = Unity z; yaw 0 faces +z
            Seats.Add(new RigPose(new Vec3(0f, 0f, -hw - 1.5f), 0f));            // near sideline, centre
            Seats.Add(new RigPose(new Vec3(-hl - 1.5f, 0f, 0f), 90f));           // left baseline
            Seats.Add(new RigPose(new Vec3(hl + 1.5f, 0f, 0f), 270f));           // right baseline
            Seats.Add(new RigPose(new Vec3(-hl * 0.5f, standHeightM, -hw - 5f), 20f)); // raised stand
            Seats.Add(new RigPose(new Vec3(0f, 0f, hw + 1.5f), 180f));           // far sideline
            Seats.Add(new RigPose(new Vec3(0f, 0f, 0f), 90f));                   // centre court, on the floor
            SeatIndex = 0;
        }

        private RigPose OriginPose()
        {
            return new RigPose(origin.position.ToCore(), origin.eulerAngles.y);
        }

        private void SetOrigin(RigPose p)
        {
            origin.SetPositionAndRotation(p.Position.ToUnity(), Quaternion.Euler(0f, p.YawDeg, 0f));
        }

        private Vec3 World(Vec3 courtLocal) { return courtRoot != null ? courtRoot.TransformPoint(courtLocal.ToUnity()).ToCore() : courtLocal; }
        private float WorldYaw(float yaw) { return courtRoot != null ? yaw + courtRoot.eulerAngles.y : yaw; }

        /// <summary>Fade-teleport to seat <paramref name="i"/> (wrapped).</summary>
        public void GoToSeat(int i)
        {
            if (Seats.Count == 0) return;
            SeatIndex = ((i % Seats.Count) + Seats.Count) % Seats.Count;
            RigPose s = Seats[SeatIndex];
            Teleport.Request(World(s.Position), WorldYaw(s.YawDeg));
        }

        private void Update()
        {
            if (origin == null || head == null || input == null) return;
            float dt = Time.deltaTime;
            if (input.NextPlayer && selection != null) selection.Next();
            if (mode != XrViewMode.Tabletop)
            {
                if (input.NextSeat) { mode = XrViewMode.Seats; GoToSeat(SeatIndex + 1); }
                if (input.Follow) { mode = mode == XrViewMode.FollowSeat ? XrViewMode.Seats : XrViewMode.FollowSeat; Follow.Reset(); }
                if (input.SnapTurn != 0 && !Teleport.Busy) SetOrigin(Comfort.SnapTurn(OriginPose(), head.position.ToCore(), input.SnapTurn * snapTurnDeg));
            }
            float vignette = 0f;
            if (mode == XrViewMode.FollowSeat && !Teleport.Busy) vignette = FollowStep(dt);
            RigPose o = OriginPose();
            if (Teleport.Update(dt, ref o, head.position.ToCore(), head.eulerAngles.y)) SetOrigin(o);
            if (overlay != null) { overlay.Fade = Teleport.Fade; overlay.Vignette = vignette; }
        }

        // the follow seat: glide the origin horizontally toward the seat beside the selected player (bounded speed)
        private float FollowStep(float dt)
        {
            PlayerAvatar target = selection != null ? selection.Selected : null;
            if (target == null) return 0f;
            Vec3 player = World(target.Current.Position);
            bool teleport;
            Vec3 step = Follow.Step(head.position.ToCore(), player, dt, out teleport);
            if (teleport)
            {
                Vec3 seat = Follow.SeatFor(player);
                Teleport.Request(seat, head.eulerAngles.y);   // keep the facing: no forced turn
                Follow.Reset();
                return 0f;
            }
            origin.position += step.ToUnity();
            return Follow.Vignette;
        }
    }
}
