// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>World-space text with the built-in font (TextMesh: no TextMeshPro dependency).</summary>
    public static class Labels
    {
        private static Font _font;

        /// <summary>Add a TextMesh to <paramref name="go"/> with Unity's built-in runtime font
        /// ("LegacyRuntime.ttf", Unity 2022.2 and later) and its material.</summary>
        public static TextMesh Add(GameObject go, float characterSize, int fontSize, TextAnchor anchor)
        {
            if (_font == null) _font = Resources.GetBuiltinResource<Font>("LegacyRuntime.ttf");
            TextMesh text = go.GetComponent<TextMesh>();
            if (text == null) text = go.AddComponent<TextMesh>();
            if (_font != null)
            {
                text.font = _font;
                MeshRenderer r = go.GetComponent<MeshRenderer>();
                if (r != null) r.sharedMaterial = _font.material;
            }
            text.characterSize = characterSize;
            text.fontSize = fontSize;
            text.anchor = anchor;
            return text;
        }
    }
}
