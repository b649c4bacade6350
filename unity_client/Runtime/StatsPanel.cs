// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using Courtside.Core.Wire;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>A world-space text panel that floats beside the selected player (the camera controller's
    /// selection), facing the viewer: name, number, speed, distance, top speed, sprints (from Stats, ~1 Hz).</summary>
    [AddComponentMenu("Courtside/Stats Panel")]
    public sealed class StatsPanel : MonoBehaviour
    {
        public CourtsideConnection connection;
        public AvatarManager avatars;
        public CameraModeController cameras;
        [Tooltip("Offset from the player's head (m): right, up")]
        public Vector2 offset = new Vector2(0.6f, 0.3f);
        private TextMesh _text;

        private void Awake()
        {
            _text = Labels.Add(gameObject, 0.03f, 48, TextAnchor.LowerLeft);
        }

        private void LateUpdate()
        {
            PlayerAvatar a = null;
            if (cameras == null || avatars == null || cameras.SelectedPlayer < 0 ||
                !avatars.Avatars.TryGetValue(cameras.SelectedPlayer, out a) || a == null)
            {
                _text.text = "";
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
            string title = p != null ? ("#" + p.Number + " " + p.Name).Trim() : "player " + a.PlayerId;
            if (s == null) { _text.text = title; return; }
            _text.text = title
                + "\nspeed " + s.SpeedMps.ToString("F1") + " m/s   top " + s.TopSpeedMps.ToString("F1")
                + "\ndistance " + s.DistanceM.ToString("F0") + " m"
                + "\nsprints " + s.SprintCount + " (" + s.SprintDistanceM.ToString("F0") + " m)";
        }
    }
}
