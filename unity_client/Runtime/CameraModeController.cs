// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using System.Collections.Generic;
using Courtside.Core;
using UnityEngine;
using UnityEngine.XR;

namespace Courtside.Unity
{
    /// <summary>
    /// The viewing modes (Core's OrbitCamera, FreeCamera, FollowCamera, FirstPersonCamera) driving either a plain
    /// camera (editor, desktop) or, on a headset, the XR rig's root so that the tracked head lands at the mode's
    /// position (only yaw is applied to the rig: the user's own head supplies pitch and roll).
    /// Input: mouse and keyboard in the editor (right drag = look/orbit, wheel = zoom, WASD/QE = move,
    /// Tab = next mode, N = next player); XR controllers on device (right thumbstick = orbit / move,
    /// right primary button = next mode, right secondary button = next player); on HoloLens 2 an air tap of the
    /// right hand = next mode, of the left hand = next player.
    /// </summary>
    [AddComponentMenu("Courtside/Camera Mode Controller")]
    public sealed class CameraModeController : MonoBehaviour
    {
        public AvatarManager avatars;
        [Tooltip("The camera to move (desktop); empty = Camera.main")]
        public Transform cameraTransform;
        [Tooltip("On a headset: the XR Origin / camera rig root to move; empty = move the camera itself")]
        public Transform xrRigRoot;
        [Tooltip("The court origin (avatars' parent); empty = world origin")]
        public Transform courtRoot;
        public CameraMode mode = CameraMode.Orbit;
        public float moveSpeed = 6f;
        public float lookSpeed = 120f;

        public readonly OrbitCamera Orbit = new OrbitCamera();
        public readonly FreeCamera Free = new FreeCamera();
        public readonly FollowCamera Follow = new FollowCamera();
        public readonly FirstPersonCamera FirstPerson = new FirstPersonCamera();
        /// <summary>The followed / first-person player (-1 = none).</summary>
        public int SelectedPlayer = -1;

        private bool _primaryWas, _secondaryWas;
        private readonly List<InputDevice> _devices = new List<InputDevice>();

        private void Start()
        {
            if (cameraTransform == null && Camera.main != null) cameraTransform = Camera.main.transform;
        }

        private void LateUpdate()
        {
            if (cameraTransform == null) return;
            float dt = Time.deltaTime;
            ReadInput(dt);
            CameraPose pose;
            PlayerAvatar target = Selected();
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
            Place(pose);
        }

        private PlayerAvatar Selected()
        {
            if (avatars == null) return null;
            PlayerAvatar a;
            if (SelectedPlayer >= 0 && avatars.Avatars.TryGetValue(SelectedPlayer, out a) && a != null && a.Current != null) return a;
            return null;
        }

        /// <summary>Select the next player (in id order) for Follow and First person.</summary>
        public void NextPlayer()
        {
            if (avatars == null || avatars.Avatars.Count == 0) return;
            var ids = new List<int>(avatars.Avatars.Keys);
            ids.Sort();
            int i = ids.IndexOf(SelectedPlayer);
            SelectedPlayer = ids[(i + 1) % ids.Count];
            Follow.Reset();
            FirstPerson.Reset();
        }

        public void NextMode()
        {
            mode = (CameraMode)(((int)mode + 1) % 4);
            if ((mode == CameraMode.Follow || mode == CameraMode.FirstPerson) && SelectedPlayer < 0) NextPlayer();
            if (mode == CameraMode.Free)
            {
                // start free flight where the camera is
                Free.Position = cameraTransform.position.ToCore();
                Free.YawDeg = cameraTransform.eulerAngles.y;
            }
        }

        private void Place(CameraPose pose)
        {
            Vector3 p = pose.Position.ToUnity();
            Quaternion r = pose.Rotation.ToUnity();
            if (courtRoot != null) { p = courtRoot.TransformPoint(p); r = courtRoot.rotation * r; }
            if (xrRigRoot == null || !XRSettings.isDeviceActive)
            {
                cameraTransform.SetPositionAndRotation(p, r);
                return;
            }
            // XR: rotate the rig about the head so the head's yaw matches, then move it so the head is at p
            float yaw = r.eulerAngles.y - cameraTransform.eulerAngles.y;
            xrRigRoot.RotateAround(cameraTransform.position, Vector3.up, yaw);
            xrRigRoot.position += p - cameraTransform.position;
        }

        private readonly List<InputDevice> _hands = new List<InputDevice>();

        private bool HandSelect(InputDeviceCharacteristics side)
        {
            InputDevices.GetDevicesWithCharacteristics(InputDeviceCharacteristics.HandTracking | side, _hands);
            bool pressed = false;
            foreach (InputDevice d in _hands)
            {
                bool b;
                if (d.TryGetFeatureValue(CommonUsages.triggerButton, out b)) pressed |= b;
            }
            return pressed;
        }

        private void ReadInput(float dt)
        {
            Vector2 stick = Vector2.zero;
            bool primary = false, secondary = false;
            InputDevices.GetDevicesWithCharacteristics(InputDeviceCharacteristics.Controller | InputDeviceCharacteristics.Right, _devices);
            foreach (InputDevice d in _devices)
            {
                Vector2 v;
                bool b;
                if (d.TryGetFeatureValue(CommonUsages.primary2DAxis, out v)) stick = v;
                if (d.TryGetFeatureValue(CommonUsages.primaryButton, out b)) primary |= b;
                if (d.TryGetFeatureValue(CommonUsages.secondaryButton, out b)) secondary |= b;
            }
            // HoloLens 2 (no controllers): an air tap ("select", reported as the trigger button of a tracked hand) of
            // the right hand = next mode, of the left hand = next player. Untested on a device.
            if (_devices.Count == 0)
            {
                primary = HandSelect(InputDeviceCharacteristics.Right);
                secondary = HandSelect(InputDeviceCharacteristics.Left);
            }
            if (primary && !_primaryWas) NextMode();
            if (secondary && !_secondaryWas) NextPlayer();
            _primaryWas = primary;
            _secondaryWas = secondary;
            float look = lookSpeed * dt;
            if (mode == CameraMode.Orbit) Orbit.Rotate(stick.x * look, -stick.y * look * 0.5f);
            else if (mode == CameraMode.Free) { Free.Look(stick.x * look, 0f); Free.Move(new Vec3(0f, 0f, stick.y * moveSpeed * dt)); }
#if ENABLE_LEGACY_INPUT_MANAGER
            if (Input.GetKeyDown(KeyCode.Tab)) NextMode();
            if (Input.GetKeyDown(KeyCode.N)) NextPlayer();
            float wheel = Input.mouseScrollDelta.y;
            bool drag = Input.GetMouseButton(1);
            float mx = drag ? Input.GetAxis("Mouse X") * 3f : 0f, my = drag ? Input.GetAxis("Mouse Y") * 3f : 0f;
            if (mode == CameraMode.Orbit) Orbit.Rotate(mx, -my, wheel != 0f ? Mathf.Pow(0.9f, wheel) : 1f);
            else if (mode == CameraMode.Free)
            {
                Free.Look(mx, -my);
                var move = new Vec3((Input.GetKey(KeyCode.D) ? 1 : 0) - (Input.GetKey(KeyCode.A) ? 1 : 0),
                                    (Input.GetKey(KeyCode.E) ? 1 : 0) - (Input.GetKey(KeyCode.Q) ? 1 : 0),
                                    (Input.GetKey(KeyCode.W) ? 1 : 0) - (Input.GetKey(KeyCode.S) ? 1 : 0));
                Free.Move(move * (moveSpeed * dt * (Input.GetKey(KeyCode.LeftShift) ? 3f : 1f)));
            }
#elif ENABLE_INPUT_SYSTEM && COURTSIDE_INPUT_SYSTEM
            var kb = UnityEngine.InputSystem.Keyboard.current;
            var mouse = UnityEngine.InputSystem.Mouse.current;
            if (kb != null && kb.tabKey.wasPressedThisFrame) NextMode();
            if (kb != null && kb.nKey.wasPressedThisFrame) NextPlayer();
            if (mouse != null)
            {
                bool drag = mouse.rightButton.isPressed;
                Vector2 delta = drag ? mouse.delta.ReadValue() * 0.3f : Vector2.zero;
                float wheel = mouse.scroll.ReadValue().y / 120f;
                if (mode == CameraMode.Orbit) Orbit.Rotate(delta.x, -delta.y, wheel != 0f ? Mathf.Pow(0.9f, wheel) : 1f);
                else if (mode == CameraMode.Free) Free.Look(delta.x, -delta.y);
            }
            if (kb != null && mode == CameraMode.Free)
            {
                var move = new Vec3((kb.dKey.isPressed ? 1 : 0) - (kb.aKey.isPressed ? 1 : 0),
                                    (kb.eKey.isPressed ? 1 : 0) - (kb.qKey.isPressed ? 1 : 0),
                                    (kb.wKey.isPressed ? 1 : 0) - (kb.sKey.isPressed ? 1 : 0));
                Free.Move(move * (moveSpeed * dt * (kb.leftShiftKey.isPressed ? 3f : 1f)));
            }
#endif
        }
    }
}
