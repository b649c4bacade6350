// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;
using UnityEngine.XR;

namespace Courtside.Unity
{
    /// <summary>
    /// Seek / pause / speed for a replay server (`courtside replay`), shown only when Hello.is_replay.
    /// Desktop: an IMGUI bar (IMGUI is not drawn in XR) and Space = pause/resume. XR (CourtsideInput actions):
    /// left controller Y = pause/resume, left thumbstick left/right = seek ∓/± <see cref="xrSeekStepS"/> seconds.
    /// </summary>
    [AddComponentMenu("Courtside/Replay Controls")]
    public sealed class ReplayControls : MonoBehaviour
    {
        public CourtsideConnection connection;
        public CourtsideInput input;
        public float xrSeekStepS = 5f;
        private bool _paused;
        private float _speed = 1f;
        private float _dragFraction = -1f;
        private static readonly float[] Speeds = { 0.5f, 1f, 2f };
        private static readonly string[] SpeedLabels = { "0.5x", "1x", "2x" };

        private bool Active { get { return connection != null && connection.Hello != null && connection.Hello.IsReplay; } }

        private void Update()
        {
            if (!Active || input == null) return;
            if (input.Pause) TogglePause();
            if (input.SeekStep != 0) connection.Seek(relativeUs: (long)(input.SeekStep * xrSeekStepS * 1e6));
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
            for (int i = 0; i < Speeds.Length; i++)
                if (GUILayout.Toggle(Mathf.Approximately(_speed, Speeds[i]), SpeedLabels[i], GUILayout.Width(45)) && !Mathf.Approximately(_speed, Speeds[i]))
                {
                    _speed = Speeds[i];
                    connection.Seek(speed: Speeds[i]);
                }
            GUILayout.EndHorizontal();
            GUILayout.EndArea();
        }
    }
}
