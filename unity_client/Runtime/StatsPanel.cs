// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using Courtside.Core.Wire;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>A world-space text panel that floats beside the selected player (the shared PlayerSelection),
    /// facing the viewer: name, number, speed, distance, top speed, sprints (from Stats, ~1 Hz).</summary>
    [AddComponentMenu("Courtside/Stats Panel")]
    public sealed class StatsPanel : MonoBehaviour
    {
        public CourtsideConnection connection;
        public PlayerSelection selection;
        [Tooltip("Offset from the player's head (m): right, up")]
        public Vector2 offset = new Vector2(0.6f, 0.3f);
        private Label _text;
        private PlayerStatsMsg _shown;
        private int _shownId = -1;

        private void Awake()
        {
            _text = Label.Add(gameObject, 0.12f, true);
        }

        private void LateUpdate()
        {
            PlayerAvatar a = selection != null ? selection.Selected : null;
            if (a == null || connection == null)
            {
                _text.Text = "";
                _shownId = -1;
                return;
            }
            Camera cam = Camera.main;
            Vector3 head = a.HeadWorld();
            Vector3 right = cam != null ? cam.transform.right : Vector3.right;
            transform.position = head + right * offset.x + Vector3.up * offset.y;
            if (cam != null) transform.rotation = Quaternion.LookRotation(transform.position - cam.transform.position);
            PlayerProfile p;
            PlayerStatsMsg s;
            connection.Roster.TryGetValue(a.PlayerId, out p);
            connection.LatestStats.TryGetValue(a.PlayerId, out s);
            if (a.PlayerId == _shownId && ReferenceEquals(s, _shown)) return;   // text only rebuilt when stats change (~1 Hz)
            _shownId = a.PlayerId;
            _shown = s;
            string title = p != null ? ("#" + p.Number + " " + p.Name).Trim() : "player " + a.PlayerId;
            if (s == null) { _text.Text = title; return; }
            _text.Text = title
                + "\nspeed " + s.SpeedMps.ToString("F1") + " m/s   top " + s.TopSpeedMps.ToString("F1")
                + "\ndistance " + s.DistanceM.ToString("F0") + " m"
                + "\nsprints " + s.SprintCount + " (" + s.SprintDistanceM.ToString("F0") + " m)";
        }
    }
}
