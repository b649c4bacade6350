// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>
    /// World-space text: TextMeshPro when the package is present (COURTSIDE_TMP, from com.unity.textmeshpro /
    /// com.unity.ugui 2.x), else the built-in TextMesh with Unity's runtime font. Text is only rebuilt when it changes.
    /// </summary>
    public sealed class Label
    {
#if COURTSIDE_TMP
        private readonly TMPro.TextMeshPro _tmp;
#else
        private static Font _font;
        private readonly TextMesh _mesh;
#endif
        private string _text = "";
        public readonly GameObject GameObject;

        private Label(GameObject go, float heightM, bool leftAligned)
        {
            GameObject = go;
#if COURTSIDE_TMP
            _tmp = go.AddComponent<TMPro.TextMeshPro>();
            _tmp.fontSize = heightM * 10f;   // a world-space TextMeshPro: 10 points = 1 m of line height
            _tmp.alignment = leftAligned ? TMPro.TextAlignmentOptions.BottomLeft : TMPro.TextAlignmentOptions.Center;
            _tmp.enableWordWrapping = false;
#else
            _mesh = go.GetComponent<TextMesh>();
            if (_mesh == null) _mesh = go.AddComponent<TextMesh>();
            if (_font == null) _font = Resources.GetBuiltinResource<Font>("LegacyRuntime.ttf");
            if (_font != null)
            {
                _mesh.font = _font;
                MeshRenderer r = go.GetComponent<MeshRenderer>();
                if (r != null) r.sharedMaterial = _font.material;
            }
            _mesh.fontSize = 64;
            _mesh.characterSize = heightM * 0.1f;   // TextMesh: line height ~ characterSize x fontSize / 64 x 10
            _mesh.anchor = leftAligned ? TextAnchor.LowerLeft : TextAnchor.MiddleCenter;
#endif
        }

        /// <summary>A label on <paramref name="go"/>, <paramref name="heightM"/> metres per line.</summary>
        public static Label Add(GameObject go, float heightM, bool leftAligned = false) { return new Label(go, heightM, leftAligned); }

        public string Text
        {
            get { return _text; }
            set
            {
                if (value == null) value = "";
                if (value == _text) return;
                _text = value;
#if COURTSIDE_TMP
                _tmp.text = value;
#else
                _mesh.text = value;
#endif
            }
        }

        public Color Color
        {
            set
            {
#if COURTSIDE_TMP
                _tmp.color = value;
#else
                _mesh.color = value;
#endif
            }
        }
    }
}
