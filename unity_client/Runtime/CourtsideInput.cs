// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;
#if COURTSIDE_INPUT_SYSTEM
using UnityEngine.InputSystem;
#endif

namespace Courtside.Unity
{
    /// <summary>
    /// Every Courtside input as Input System actions (built in code, so no asset is needed; assign
    /// <see cref="overrides"/> to rebind), read once per frame into plain fields the viewers use.
    /// Bindings (OpenXR): controllers on Quest (A = next seat, B = follow, X = next player, Y = pause a replay, right
    /// stick = snap turn, left stick = seek, grips = two-hand scale / rotate, trigger = place); hands on Quest and
    /// HoloLens 2 arrive as a Controller device whose pinch / air tap is <c>primaryButton</c> (right = next seat or
    /// place, left = next player; both held = two-hand scale / rotate). Desktop: Tab, N, F, Space, right-drag look,
    /// wheel zoom, WASD/QE move, left click = place.
    /// Without the Input System package only the desktop keys work (legacy Input Manager).
    /// </summary>
    [DefaultExecutionOrder(-90)]
    [AddComponentMenu("Courtside/Courtside Input")]
    public sealed class CourtsideInput : MonoBehaviour
    {
#if COURTSIDE_INPUT_SYSTEM
        [Tooltip("Optional: an actions asset with a map 'Courtside' whose action names match these (replaces the built-in bindings)")]
        public InputActionAsset overrides;
#endif
        // this frame's input (read by CameraModeController, XrViewer, ArTabletop, ReplayControls)
        public bool NextSeat, NextPlayer, Follow, Select, SelectHeld, Pause;
        public int SnapTurn, SeekStep;   // -1, 0, +1 on the frame a stick crosses 0.7
        public bool LeftHeld, RightHeld;
        public Vector3 LeftPosition, RightPosition;
        public Vector2 Look, Stick;
        public Vector3 Move;
        public float Zoom = 1f;

#if COURTSIDE_INPUT_SYSTEM
        private int _turnWas, _seekWas;
        private InputActionMap _map;
        private InputAction _nextSeat, _nextPlayer, _follow, _select, _pause, _turn, _seek, _leftGrab, _rightGrab,
                            _leftPos, _rightPos, _look, _lookHeld, _zoom, _moveX, _moveY, _moveZ;

        private static InputAction Button(InputActionMap map, string name, params string[] paths)
        {
            InputAction a = map.AddAction(name, InputActionType.Button);
            foreach (string p in paths) a.AddBinding(p);
            return a;
        }

        private static InputAction Value(InputActionMap map, string name, string layout, params string[] paths)
        {
            InputAction a = map.AddAction(name, InputActionType.Value, null, null, null, null, layout);
            foreach (string p in paths) a.AddBinding(p);
            return a;
        }

        private static InputAction Axis(InputActionMap map, string name, string negative, string positive)
        {
            InputAction a = map.AddAction(name, InputActionType.Value, null, null, null, null, "Axis");
            a.AddCompositeBinding("1DAxis").With("Negative", negative).With("Positive", positive);
            return a;
        }

        private void Build()
        {
            if (overrides != null && overrides.FindActionMap("Courtside") != null) _map = overrides.FindActionMap("Courtside");
            else
            {
                var m = new InputActionMap("Courtside");
                Button(m, "NextSeat", "<XRController>{RightHand}/{PrimaryButton}", "<Keyboard>/tab");
                Button(m, "NextPlayer", "<XRController>{LeftHand}/{PrimaryButton}", "<Keyboard>/n");
                Button(m, "Follow", "<XRController>{RightHand}/{SecondaryButton}", "<Keyboard>/f");
                Button(m, "Select", "<XRController>{RightHand}/{TriggerButton}", "<XRController>{RightHand}/{PrimaryButton}", "<Mouse>/leftButton");
                Button(m, "Pause", "<XRController>{LeftHand}/{SecondaryButton}", "<Keyboard>/space");
                Value(m, "Turn", "Vector2", "<XRController>{RightHand}/{Primary2DAxis}");
                Value(m, "Seek", "Vector2", "<XRController>{LeftHand}/{Primary2DAxis}");
                Button(m, "LeftGrab", "<XRController>{LeftHand}/{GripButton}", "<XRController>{LeftHand}/{PrimaryButton}");
                Button(m, "RightGrab", "<XRController>{RightHand}/{GripButton}", "<XRController>{RightHand}/{PrimaryButton}");
                Value(m, "LeftPosition", "Vector3", "<XRController>{LeftHand}/devicePosition");
                Value(m, "RightPosition", "Vector3", "<XRController>{RightHand}/devicePosition");
                Value(m, "Look", "Vector2", "<Mouse>/delta");
                Button(m, "LookHeld", "<Mouse>/rightButton");
                Value(m, "Zoom", "Axis", "<Mouse>/scroll/y");
                Axis(m, "MoveX", "<Keyboard>/a", "<Keyboard>/d");
                Axis(m, "MoveY", "<Keyboard>/q", "<Keyboard>/e");
                Axis(m, "MoveZ", "<Keyboard>/s", "<Keyboard>/w");
                _map = m;
            }
            _nextSeat = _map.FindAction("NextSeat"); _nextPlayer = _map.FindAction("NextPlayer"); _follow = _map.FindAction("Follow");
            _select = _map.FindAction("Select"); _pause = _map.FindAction("Pause"); _turn = _map.FindAction("Turn");
            _seek = _map.FindAction("Seek"); _leftGrab = _map.FindAction("LeftGrab"); _rightGrab = _map.FindAction("RightGrab");
            _leftPos = _map.FindAction("LeftPosition"); _rightPos = _map.FindAction("RightPosition"); _look = _map.FindAction("Look");
            _lookHeld = _map.FindAction("LookHeld"); _zoom = _map.FindAction("Zoom");
            _moveX = _map.FindAction("MoveX"); _moveY = _map.FindAction("MoveY"); _moveZ = _map.FindAction("MoveZ");
        }

        private void OnEnable()
        {
            if (_map == null) Build();
            _map.Enable();
        }

        private void OnDisable() { if (_map != null) _map.Disable(); }

        private static bool Pressed(InputAction a) { return a != null && a.WasPressedThisFrame(); }
        private static bool Held(InputAction a) { return a != null && a.IsPressed(); }
        private static Vector2 V2(InputAction a) { return a != null ? a.ReadValue<Vector2>() : Vector2.zero; }
        private static Vector3 V3(InputAction a) { return a != null ? a.ReadValue<Vector3>() : Vector3.zero; }
        private static float F(InputAction a) { return a != null ? a.ReadValue<float>() : 0f; }

        private void Update()
        {
            NextSeat = Pressed(_nextSeat); NextPlayer = Pressed(_nextPlayer); Follow = Pressed(_follow);
            Select = Pressed(_select); SelectHeld = Held(_select); Pause = Pressed(_pause);
            LeftHeld = Held(_leftGrab); RightHeld = Held(_rightGrab);
            LeftPosition = V3(_leftPos); RightPosition = V3(_rightPos);
            Stick = V2(_turn);
            SnapTurn = Edge(Stick.x, ref _turnWas);
            SeekStep = Edge(V2(_seek).x, ref _seekWas);
            Look = Held(_lookHeld) ? V2(_look) * 0.3f : Vector2.zero;
            float wheel = F(_zoom) / 120f;
            Zoom = wheel != 0f ? Mathf.Pow(0.9f, wheel) : 1f;
            Move = new Vector3(F(_moveX), F(_moveY), F(_moveZ));
        }
#else
        private void Update()
        {
#if ENABLE_LEGACY_INPUT_MANAGER
            NextSeat = Input.GetKeyDown(KeyCode.Tab); NextPlayer = Input.GetKeyDown(KeyCode.N); Follow = Input.GetKeyDown(KeyCode.F);
            Select = Input.GetMouseButtonDown(0); SelectHeld = Input.GetMouseButton(0); Pause = Input.GetKeyDown(KeyCode.Space);
            bool drag = Input.GetMouseButton(1);
            Look = drag ? new Vector2(Input.GetAxis("Mouse X") * 3f, Input.GetAxis("Mouse Y") * 3f) : Vector2.zero;
            float wheel = Input.mouseScrollDelta.y;
            Zoom = wheel != 0f ? Mathf.Pow(0.9f, wheel) : 1f;
            Move = new Vector3((Input.GetKey(KeyCode.D) ? 1 : 0) - (Input.GetKey(KeyCode.A) ? 1 : 0),
                               (Input.GetKey(KeyCode.E) ? 1 : 0) - (Input.GetKey(KeyCode.Q) ? 1 : 0),
                               (Input.GetKey(KeyCode.W) ? 1 : 0) - (Input.GetKey(KeyCode.S) ? 1 : 0));
#endif
        }
#endif

        /// <summary>-1 / +1 on the frame a stick axis crosses ±0.7, else 0 (one snap per push).</summary>
        public static int Edge(float x, ref int was)
        {
            int dir = x > 0.7f ? 1 : x < -0.7f ? -1 : 0;
            int edge = dir != 0 && dir != was ? dir : 0;
            was = dir;
            return edge;
        }
    }
}
