// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using Courtside.Core;
using Courtside.Core.Wire;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>Draws the court from Hello: a floor quad, the painted lines (LineRenderers) and the hoops.</summary>
    [AddComponentMenu("Courtside/Court View")]
    public sealed class CourtView : MonoBehaviour
    {
        public CourtsideConnection connection;
        public Material lineMaterial;
        public Material floorMaterial;
        public Color lineColour = Color.white;
        public Color floorColour = new Color(0.76f, 0.55f, 0.33f);
        public float lineWidth = 0.05f;
        [Tooltip("Floor margin around the playing area (m)")]
        public float margin = 2f;
        [Tooltip("Draw the opaque floor (off in AR / passthrough: only lines, hoops and players over the room)")]
        public bool drawFloor = true;

        private bool _subscribed;

        private void OnEnable() { Subscribe(); }
        private void Start() { Subscribe(); }

        private void OnDisable()
        {
            if (_subscribed && connection != null) connection.HelloReceived -= Build;
            _subscribed = false;
        }

        private void Subscribe()
        {
            if (_subscribed || connection == null) return;
            connection.HelloReceived += Build;
            _subscribed = true;
            if (connection.Hello != null) Build(connection.Hello);
        }

        private void Build(Hello hello)
        {
            for (int i = transform.childCount - 1; i >= 0; i--) Destroy(transform.GetChild(i).gameObject);
            Court court = hello.Court;
            if (court == null) return;
            if (drawFloor) BuildFloor(court);
            BuildLines(court);
        }

        private void BuildFloor(Court court)
        {
            GameObject floor = GameObject.CreatePrimitive(PrimitiveType.Quad);
            Destroy(floor.GetComponent<Collider>());
            floor.name = "Floor";
            floor.transform.SetParent(transform, false);
            floor.transform.localRotation = Quaternion.Euler(90f, 0f, 0f);
            // court x (length) -> Unity x, court y (width) -> Unity z
            floor.transform.localScale = new Vector3(court.LengthM + 2 * margin, court.WidthM + 2 * margin, 1f);
            floor.transform.localPosition = new Vector3(0f, -0.005f, 0f);
            Renderer fr = floor.GetComponent<Renderer>();
            if (floorMaterial != null) fr.sharedMaterial = floorMaterial;
            Tint(fr, floorColour);
        }

        private static void Tint(Renderer r, Color c)
        {
            var block = new MaterialPropertyBlock();
            block.SetColor(Shader.PropertyToID("_BaseColor"), c);
            block.SetColor(Shader.PropertyToID("_Color"), c);
            r.SetPropertyBlock(block);
        }

        private void BuildLines(Court court)
        {
            foreach (Polyline line in court.Lines)
            {
                int n = line.XyMm.Count / 2;
                if (n < 2) continue;
                var go = new GameObject("Line");
                go.transform.SetParent(transform, false);
                var lr = go.AddComponent<LineRenderer>();
                lr.useWorldSpace = false;
                lr.positionCount = n;
                lr.widthMultiplier = lineWidth;
                lr.alignment = LineAlignment.TransformZ;
                go.transform.localRotation = Quaternion.Euler(90f, 0f, 0f);
                if (lineMaterial != null) lr.sharedMaterial = lineMaterial;
                lr.startColor = lr.endColor = lineColour;
                for (int i = 0; i < n; i++)
                {
                    Vec3 u = CourtFrame.MillimetresToUnity(line.XyMm[2 * i], line.XyMm[2 * i + 1], 2);
                    // the line lies in the rotated transform's local XY plane: Unity (x, z) -> local (x, y)
                    lr.SetPosition(i, new Vector3(u.x, u.z, -u.y));
                }
            }
            for (int h = 0; h + 3 < court.HoopsMm.Count; h += 4)
            {
                GameObject ring = GameObject.CreatePrimitive(PrimitiveType.Cylinder);
                Destroy(ring.GetComponent<Collider>());
                ring.name = "Hoop";
                ring.transform.SetParent(transform, false);
                ring.transform.localPosition = CourtFrame.MillimetresToUnity(court.HoopsMm[h], court.HoopsMm[h + 1], court.HoopsMm[h + 2]).ToUnity();
                float d = 2f * court.HoopsMm[h + 3] * 0.001f;
                ring.transform.localScale = new Vector3(d, 0.01f, d);
                Tint(ring.GetComponent<Renderer>(), new Color(1f, 0.4f, 0f));
            }
        }
    }
}
