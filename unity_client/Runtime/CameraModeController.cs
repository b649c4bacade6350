// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using Courtside.Core;
using UnityEngine;
using UnityEngine.XR;

namespace Courtside.Unity
{
    /// <summary>
    /// The desktop spectator camera (editor, PC, a flat screen): Core's OrbitCamera, FreeCamera, FollowCamera and
    /// FirstPersonCamera drive a plain camera smoothly. It never moves an XR rig: while an XR device is active it does
    /// nothing (the <see cref="XrViewer"/> places the user by comfortable discrete steps instead).
    /// Input (CourtsideInput): Tab = next mode, N = next player, right drag = look / orbit, wheel = zoom, WASD/QE = move.
    /// </summary>
    [AddComponentMenu("Courtside/Camera Mode Controller (desktop)")]
    public sealed class CameraModeController : MonoBehaviour
    {
        public AvatarManager avatars;
        public PlayerSelection selection;
        public CourtsideInput input;
        [Tooltip("The camera to move; empty = Camera.main")]
        public Transform cameraTransform;
        [Tooltip("The court origin (avatars' parent); empty = world origin")]
        public Transform courtRoot;
        public CameraMode mode = CameraMode.Orbit;
        public float moveSpeed = 6f;

        public readonly OrbitCamera Orbit = new OrbitCamera();
        public readonly FreeCamera Free = new FreeCamera();
        public readonly FollowCamera Follow = new FollowCamera();
        public readonly FirstPersonCamera FirstPerson = new FirstPersonCamera();

        /// <summary>The followed / first-person player (-1 = none).</summary>
        public int SelectedPlayer
        {
            get { return selection != null ? selection.SelectedPlayer : -1; }
            set { if (selection != null) selection.SelectedPlayer = value; }
        }

        private void Start()
        {
            if (cameraTransform == null && Camera.main != null) cameraTransform = Camera.main.transform;
        }

        private void LateUpdate()
        {
            if (cameraTransform == null || XRSettings.isDeviceActive) return;
            float dt = Time.deltaTime;
            ReadInput(dt);
            CameraPose pose;
            PlayerAvatar target = selection != null ? selection.Selected : null;
            switch (mode)
            {
                case CameraMode.Free: pose = Free.Pose(); break;
                case CameraMode.Follow:
                    if (target == null) { pose = Orbit.Pose(); break; }
                    pose = Follow.Update(target.Current.Position.Horizontal, target.Current.Velocity,
                                         CourtFrame.HeadingToUnityDirection(target.Current.HeadingRad), dt);
                    break;
                case CameraMode.FirstPerson:
                    if (target == null || target.Current.Joints == null) { pose = Orbit.Pose(); break; }
                    pose = FirstPerson.Update(target.Current.Joints, dt);
                    break;
                default: pose = Orbit.Pose(); break;
            }
            Vector3 p = pose.Position.ToUnity();
            Quaternion r = pose.Rotation.ToUnity();
            if (courtRoot != null) { p = courtRoot.TransformPoint(p); r = courtRoot.rotation * r; }
            cameraTransform.SetPositionAndRotation(p, r);
        }

        /// <summary>Select the next player (in id order) for Follow and First person.</summary>
        public void NextPlayer()
        {
            if (selection == null) return;
            selection.Next();
            Follow.Reset();
            FirstPerson.Reset();
        }

        public void NextMode()
        {
            mode = (CameraMode)(((int)mode + 1) % 4);
            if ((mode == CameraMode.Follow || mode == CameraMode.FirstPerson) && SelectedPlayer < 0) NextPlayer();
            if (mode == CameraMode.Free && cameraTransform != null)
            {
                // start free flight where the camera is
                Free.Position = cameraTransform.position.ToCore();
                Free.YawDeg = cameraTransform.eulerAngles.y;
            }
        }

        private void ReadInput(float dt)
        {
            if (input == null) return;
            if (input.NextSeat) NextMode();
            if (input.NextPlayer) NextPlayer();
            Vector2 look = input.Look;
            if (mode == CameraMode.Orbit) Orbit.Rotate(look.x, -look.y, input.Zoom);
            else if (mode == CameraMode.Free)
            {
                Free.Look(look.x, -look.y);
                Free.Move(input.Move.ToCore() * (moveSpeed * dt));
            }
        }
    }
}
