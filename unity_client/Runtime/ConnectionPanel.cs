// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using Courtside.Core;
using UnityEngine;
using UnityEngine.XR;

namespace Courtside.Unity
{
    /// <summary>
    /// The connection status in the headset (and on the desktop): state (Connecting, Open, Stalled, Waiting ...), the
    /// server address, players, frames dropped, stalls, malformed / unknown messages and the last error, as a
    /// world-space label that stays where it is and only re-centres (gliding at most 1 m/s) once it leaves a 35° cone
    /// of the view. Server address entry: on the desktop a text field; in XR the system keyboard
    /// (TouchScreenKeyboard: HoloLens 2 and Quest 3) opened with <see cref="EditAddress"/> or the panel's button.
    /// Text is rebuilt 4 times a second, not every frame.
    /// </summary>
    [AddComponentMenu("Courtside/Connection Panel")]
    public sealed class ConnectionPanel : MonoBehaviour
    {
        public CourtsideConnection connection;
        [Tooltip("The head (XR camera); empty = Camera.main")]
        public Transform head;
        public float distanceM = 1.3f, belowEyesM = 0.35f, coneDeg = 35f, glideMps = 1f;
        [Tooltip("Show the panel only while the stream is not Open")]
        public bool onlyWhenNotOpen = false;

        private const string Keys = "[Tab] camera mode  [N] next player  right-drag look  wheel zoom  WASD/QE move";
        private Label _label;
        private float _nextText;
        private bool _gliding;
        private string _edit;
        private TouchScreenKeyboard _keyboard;
        /// <summary>The last refusal of an entered address, or null.</summary>
        public string EntryError { get; private set; }

        private void Awake()
        {
            var text = new GameObject("Text");   // a child: hiding the text must not stop this component
            text.transform.SetParent(transform, false);
            _label = Label.Add(text, 0.04f, true);
        }

        private void Start()
        {
            if (head == null && Camera.main != null) head = Camera.main.transform;
            if (head != null) Recentre(1f);
        }

        /// <summary>The status text (also what the panel shows).</summary>
        public string Status()
        {
            if (connection == null) return "Courtside: no connection component";
            StreamClient c = connection.Client;
            string s = "Courtside  " + connection.State + "\n" + connection.serverUrl + "\nplayers " + connection.Players.Count;
            if (c != null)
                s += "   dropped " + c.Dropped + "   stalls " + c.Stalls + "\nmalformed " + c.Malformed + "   unknown " +
                     c.Decode.UnknownPayloads + " / " + c.Decode.UnknownFields + " fields   bad players " + c.Decode.DroppedPlayers;
            if (connection.LastError != null) s += "\n" + connection.LastError;
            if (EntryError != null) s += "\n" + EntryError;
            return s;
        }

        /// <summary>Open the system keyboard to type a server address (XR), or the desktop text field.</summary>
        public void EditAddress()
        {
            _edit = connection != null ? connection.serverUrl : "";
            if (XRSettings.isDeviceActive && TouchScreenKeyboard.isSupported)
                _keyboard = TouchScreenKeyboard.Open(_edit, TouchScreenKeyboardType.URL, false, false, false, false, "ws://host:8765/");
        }

        /// <summary>Use an entered address (validated by the connection).</summary>
        public void Submit(string url)
        {
            EntryError = connection != null ? connection.SetServer(url) : "no connection";
            _edit = null;
        }

        private void Update()
        {
            if (_keyboard != null && _keyboard.status != TouchScreenKeyboard.Status.Visible)
            {
                if (_keyboard.status == TouchScreenKeyboard.Status.Done) Submit(_keyboard.text);
                _keyboard = null;
            }
            bool show = !onlyWhenNotOpen || connection == null || connection.State != ConnectionState.Open;
            _label.GameObject.SetActive(show && XRSettings.isDeviceActive);   // the desktop gets the IMGUI panel
            if (!show) return;
            if (Time.unscaledTime >= _nextText) { _label.Text = Status(); _nextText = Time.unscaledTime + 0.25f; }
            if (head != null) Follow(Time.unscaledDeltaTime);
        }

        // lazy follow: the panel stays world-locked until it leaves the cone, then glides back at a bounded speed
        private void Follow(float dt)
        {
            Vector3 to = transform.position - head.position;
            float off = Vector3.Angle(head.forward, to);
            if (off > coneDeg) _gliding = true;
            if (_gliding) Recentre(dt);
            transform.rotation = Quaternion.LookRotation(transform.position - head.position);
        }

        private void Recentre(float dt)
        {
            Vector3 fwd = head.forward;
            fwd.y = 0f;
            if (fwd.sqrMagnitude < 1e-4f) fwd = Vector3.forward;
            Vector3 goal = head.position + fwd.normalized * distanceM + Vector3.down * belowEyesM;
            Vector3 d = goal - transform.position;
            float step = glideMps * dt;
            if (d.magnitude <= step || dt >= 1f) { transform.position = goal; _gliding = false; }
            else transform.position += d.normalized * step;
        }

        private void OnGUI()
        {
            if (XRSettings.isDeviceActive || connection == null) return;
            GUILayout.BeginArea(new Rect(10, 10, 560, 220));
            GUILayout.Label(Status());
            GUILayout.Label(Keys);
            GUILayout.BeginHorizontal();
            if (_edit == null) { if (GUILayout.Button("Server...", GUILayout.Width(90))) EditAddress(); }
            else
            {
                _edit = GUILayout.TextField(_edit, GUILayout.Width(300));
                if (GUILayout.Button("Connect", GUILayout.Width(80))) Submit(_edit);
                if (GUILayout.Button("Cancel", GUILayout.Width(70))) _edit = null;
            }
            GUILayout.EndHorizontal();
            GUILayout.EndArea();
        }
    }
}
