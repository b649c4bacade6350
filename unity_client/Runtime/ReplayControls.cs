// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;
using UnityEngine.XR;

namespace Courtside.Unity
{
    /// <summary>
    /// Seek / pause / speed for a replay server (`courtside replay`), shown only when Hello.is_replay.
    /// Desktop: an IMGUI bar (IMGUI is not drawn in XR). XR: left controller primary button = pause/resume,
    /// left thumbstick left/right = seek ∓/± <see cref="xrSeekStepS"/> seconds.
    /// </summary>
    [AddComponentMenu("Courtside/Replay Controls")]
    public sealed class ReplayControls : MonoBehaviour
    {
        public CourtsideConnection connection;
        public float xrSeekStepS = 5f;
        private bool _paused;
        private float _speed = 1f;
        private float _dragFraction = -1f;
        private bool _buttonWas;
        private int _stickWas;
        private readonly System.Collections.Generic.List<InputDevice> _devices = new System.Collections.Generic.List<InputDevice>();

        private bool Active { get { return connection != null && connection.Hello != null && connection.Hello.IsReplay; } }

        private void Update()
        {
            if (!Active) return;
            InputDevices.GetDevicesWithCharacteristics(InputDeviceCharacteristics.Controller | InputDeviceCharacteristics.Left, _devices);
            bool button = false;
            Vector2 stick = Vector2.zero;
            foreach (InputDevice d in _devices)
            {
                bool b;
                Vector2 v;
                if (d.TryGetFeatureValue(CommonUsages.primaryButton, out b)) button |= b;
                if (d.TryGetFeatureValue(CommonUsages.primary2DAxis, out v)) stick = v;
            }
            if (button && !_buttonWas) TogglePause();
            _buttonWas = button;
            int dir = stick.x > 0.7f ? 1 : stick.x < -0.7f ? -1 : 0;
            if (dir != 0 && dir != _stickWas) connection.Seek(relativeUs: (long)(dir * xrSeekStepS * 1e6));
            _stickWas = dir;
        }

        public void TogglePause()
        {
            _paused = !_paused;
            connection.Seek(pause: _paused, resume: !_paused);
        }

        private void OnGUI()
        {
            if (!Active || XRSettings.isDeviceActive) return;
            long start = connection.Hello.StartTimeUs, end = connection.Hello.EndTimeUs;
            if (end <= start) return;
            float now = Mathf.Clamp01((float)((connection.PlaybackTimeUs - start) / (double)(end - start)));
            GUILayout.BeginArea(new Rect(10, Screen.height - 60, Screen.width - 20, 50), GUI.skin.box);
            GUILayout.BeginHorizontal();
            if (GUILayout.Button(_paused ? "Play" : "Pause", GUILayout.Width(70))) TogglePause();
            if (GUILayout.Button("-10 s", GUILayout.Width(60))) connection.Seek(relativeUs: -10000000);
            if (GUILayout.Button("+10 s", GUILayout.Width(60))) connection.Seek(relativeUs: 10000000);
            float shown = _dragFraction >= 0f ? _dragFraction : now;
            float v = GUILayout.HorizontalSlider(shown, 0f, 1f);
            if (Mathf.Abs(v - shown) > 1e-4f) _dragFraction = v;
            if (_dragFraction >= 0f && Event.current.type == EventType.MouseUp)
            {
                connection.Seek(timeUs: start + (long)(_dragFraction * (end - start)));
                _dragFraction = -1f;
            }
            GUILayout.Label(((connection.PlaybackTimeUs - start) / 1e6).ToString("F1") + " s", GUILayout.Width(70));
            foreach (float s in new[] { 0.5f, 1f, 2f })
                if (GUILayout.Toggle(Mathf.Approximately(_speed, s), s + "x", GUILayout.Width(45)) && !Mathf.Approximately(_speed, s))
                {
                    _speed = s;
                    connection.Seek(speed: s);
                }
            GUILayout.EndHorizontal();
            GUILayout.EndArea();
        }
    }
}
