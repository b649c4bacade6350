// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>
    /// A fade to black (teleports) and a tunnelling vignette (gliding seats) drawn just in front of the XR camera:
    /// two meshes with vertex alpha and one shared material (<see cref="material"/>: any unlit transparent shader with
    /// vertex colour, e.g. "Sprites/Default", which every build keeps). Intensities are set by <see cref="XrViewer"/>.
    /// </summary>
    [AddComponentMenu("Courtside/Comfort Overlay")]
    public sealed class ComfortOverlay : MonoBehaviour
    {
        [Tooltip("Unlit transparent material with vertex colour; empty = Sprites/Default")]
        public Material material;
        [Tooltip("Distance of the overlay in front of the eyes (m); inside the near clip plane it is not drawn")]
        public float distance = 0.2f;
        [Tooltip("Vignette: the clear aperture at full intensity, as a fraction of the view")]
        [Range(0.2f, 0.9f)] public float aperture = 0.55f;

        /// <summary>Black level of the fade, [0, 1].</summary>
        public float Fade { get; set; }
        /// <summary>Vignette intensity, [0, 1] (0 = off).</summary>
        public float Vignette { get; set; }

        private Renderer _fade, _vignette;
        private MaterialPropertyBlock _block;
        private static readonly int ColorId = Shader.PropertyToID("_Color");
        private float _fadeDrawn = -1f, _vignetteDrawn = -1f;

        private void Awake()
        {
            if (material == null)
            {
                Shader s = Shader.Find("Sprites/Default");
                if (s != null) material = new Material(s);
            }
            _block = new MaterialPropertyBlock();
            Camera cam = GetComponent<Camera>();
            if (cam != null && distance < cam.nearClipPlane * 1.5f) distance = cam.nearClipPlane * 1.5f;   // else clipped away
            _fade = Part("Fade", Quad());
            _vignette = Part("Vignette", Ring(48, aperture));
        }

        private Renderer Part(string name, Mesh mesh)
        {
            var go = new GameObject(name);
            go.transform.SetParent(transform, false);
            go.transform.localPosition = new Vector3(0f, 0f, distance);
            go.transform.localScale = Vector3.one * distance * 2f;
            go.AddComponent<MeshFilter>().sharedMesh = mesh;
            var r = go.AddComponent<MeshRenderer>();
            if (material != null) r.sharedMaterial = material;
            go.SetActive(false);
            return r;
        }

        private static Mesh Quad()
        {
            var m = new Mesh();
            m.vertices = new[] { new Vector3(-2f, -2f, 0f), new Vector3(2f, -2f, 0f), new Vector3(2f, 2f, 0f), new Vector3(-2f, 2f, 0f) };
            m.colors = new[] { Color.black, Color.black, Color.black, Color.black };
            m.triangles = new[] { 0, 2, 1, 0, 3, 2 };
            return m;
        }

        // a ring: opaque black outside, clear at the aperture's radius (vertex alpha 1 -> 0)
        private static Mesh Ring(int segments, float inner)
        {
            var v = new Vector3[segments * 2];
            var c = new Color[segments * 2];
            var t = new int[segments * 6];
            for (int i = 0; i < segments; i++)
            {
                float a = i * Mathf.PI * 2f / segments;
                var d = new Vector3(Mathf.Cos(a), Mathf.Sin(a), 0f);
                v[2 * i] = d * inner;
                v[2 * i + 1] = d * 2f;
                c[2 * i] = new Color(0f, 0f, 0f, 0f);
                c[2 * i + 1] = Color.black;
                int j = (i + 1) % segments;
                int k = 6 * i;
                t[k] = 2 * i; t[k + 1] = 2 * i + 1; t[k + 2] = 2 * j + 1;
                t[k + 3] = 2 * i; t[k + 4] = 2 * j + 1; t[k + 5] = 2 * j;
            }
            var m = new Mesh { vertices = v, colors = c, triangles = t };
            return m;
        }

        private void LateUpdate()
        {
            Draw(_fade, Fade, ref _fadeDrawn);
            Draw(_vignette, Vignette, ref _vignetteDrawn);
        }

        private void Draw(Renderer r, float alpha, ref float drawn)
        {
            if (r == null || Mathf.Approximately(alpha, drawn)) return;
            drawn = alpha;
            r.gameObject.SetActive(alpha > 0.001f);
            _block.SetColor(ColorId, new Color(1f, 1f, 1f, Mathf.Clamp01(alpha)));
            r.SetPropertyBlock(_block);
        }
    }
}
