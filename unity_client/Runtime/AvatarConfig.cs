// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>How players are drawn: a Humanoid prefab per team (or one for all), the capsule fallback,
    /// team colours and the One Euro smoothing of joints. Create with Assets > Create > Courtside > Avatar Config.</summary>
    [CreateAssetMenu(menuName = "Courtside/Avatar Config", fileName = "CourtsideAvatarConfig")]
    public sealed class AvatarConfig : ScriptableObject
    {
        [Tooltip("Humanoid prefab (an Animator with a Humanoid avatar), facing +Z in its bind pose. Empty = capsules.")]
        public GameObject humanoidPrefab;
        [Tooltip("Optional per-team prefabs (index = team: 0, 1, 2 = officials); empty entries use humanoidPrefab")]
        public GameObject[] teamPrefabs = new GameObject[0];
        [Tooltip("Shared material of the capsule fallback (tinted per player with a MaterialPropertyBlock: _BaseColor / _Color); empty = the primitive's default")]
        public Material capsuleMaterial;
        [Tooltip("Shared transparent material for faded poses (not estimated: the last good pose held; implausible); empty = the colour is greyed instead")]
        public Material fadedMaterial;
        [Tooltip("Team colours when the roster has no kit colour (index = team)")]
        public Color[] teamColours = { new Color(0.85f, 0.15f, 0.15f), new Color(0.15f, 0.35f, 0.9f), new Color(0.1f, 0.1f, 0.1f) };
        [Tooltip("Use the roster's kit colour (0xRRGGBB) when present")]
        public bool useRosterKitColours = true;
        [Tooltip("Humanoids: tint only materials whose name contains this (case-insensitive), e.g. 'Kit' or 'Shirt'; " +
                 "empty = tint every material; '-' = never tint")]
        public string tintMaterialsNamed = "Kit";
        [Tooltip("Scale avatars to the roster's height_m")]
        public bool scaleToProfileHeight = true;
        [Tooltip("Show the shirt number above each player")]
        public bool showNumbers = true;
        [Tooltip("One Euro filter on joints: minimum cut-off (Hz); lower = smoother")]
        public float smoothingMinCutoff = 1.5f;
        [Tooltip("One Euro filter on joints: speed coefficient; higher = less lag in fast moves")]
        public float smoothingBeta = 0.5f;
        [Tooltip("Capsule radius (m) of the fallback limbs")]
        public float capsuleRadius = 0.06f;
        [Tooltip("Remove an avatar after its player has been missing this long (s); removed avatars are pooled for reuse")]
        public float removeAfterSeconds = 1.5f;
        [Tooltip("Keep a not-estimated player's last good pose (faded) for at most this long (s)")]
        public float holdPoseSeconds = 5f;
        [Tooltip("Opacity of a held or implausible pose")]
        [Range(0.05f, 1f)] public float fadedAlpha = 0.35f;

        public GameObject PrefabFor(int team)
        {
            if (team >= 0 && team < teamPrefabs.Length && teamPrefabs[team] != null) return teamPrefabs[team];
            return humanoidPrefab;
        }

        public Color ColourFor(int team)
        {
            if (teamColours != null && team >= 0 && team < teamColours.Length) return teamColours[team];
            return Color.grey;
        }
    }
}
