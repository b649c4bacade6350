// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using System.Collections.Generic;
using Courtside.Core;
using Courtside.Core.Wire;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>
    /// One avatar per player of <see cref="CourtsideConnection.Players"/>: a Humanoid prefab driven by Core's
    /// Retargeter (bone rotations from the 15 joints), or capsules between the joints when there is no prefab or
    /// the player has no pose; team colour and shirt number from the roster.
    /// </summary>
    [AddComponentMenu("Courtside/Avatar Manager")]
    public sealed class AvatarManager : MonoBehaviour
    {
        public CourtsideConnection connection;
        public AvatarConfig config;
        [Tooltip("Parent of the avatars (the court origin); empty = this transform")]
        public Transform courtRoot;

        /// <summary>Avatars by player id.</summary>
        public readonly Dictionary<int, PlayerAvatar> Avatars = new Dictionary<int, PlayerAvatar>();
        private readonly List<int> _gone = new List<int>();

        private void Awake()
        {
            if (courtRoot == null) courtRoot = transform;
            if (config == null) config = ScriptableObject.CreateInstance<AvatarConfig>();
        }

        private void Update()
        {
            if (connection == null) return;
            float now = Time.time;
            foreach (KeyValuePair<int, PlayerState> kv in connection.Players)
            {
                PlayerAvatar a;
                if (!Avatars.TryGetValue(kv.Key, out a))
                {
                    a = Create(kv.Key);
                    Avatars[kv.Key] = a;
                }
                PlayerProfile latest;
                if (connection.Roster.TryGetValue(kv.Key, out latest) && !ReferenceEquals(latest, a.Profile))
                    a.SetProfile(latest);  // a Roster update (e.g. the measured height) after the avatar was made
                a.Apply(kv.Value, Time.deltaTime);
                a.LastSeen = now;
            }
            _gone.Clear();
            foreach (KeyValuePair<int, PlayerAvatar> kv in Avatars)
                if (now - kv.Value.LastSeen > config.removeAfterSeconds) _gone.Add(kv.Key);
            foreach (int id in _gone)
            {
                if (Avatars[id] != null) Destroy(Avatars[id].gameObject);
                Avatars.Remove(id);
            }
        }

        private PlayerAvatar Create(int id)
        {
            PlayerProfile profile;
            connection.Roster.TryGetValue(id, out profile);
            int team = profile != null ? (int)profile.Team : -1;
            Color colour = config.ColourFor(team);
            if (profile != null && config.useRosterKitColours) colour = UnityConvert.Rgb(profile.KitRgb, colour);
            GameObject prefab = config.PrefabFor(team);
            var go = new GameObject("Player " + id + (profile != null ? " #" + profile.Number : ""));
            go.transform.SetParent(courtRoot, false);
            var avatar = go.AddComponent<PlayerAvatar>();
            avatar.Init(id, profile, prefab, GetMaterial(), colour, config);
            return avatar;
        }

        // The config's material, else null: the capsules keep the render pipeline's default material
        // (Shader.Find can return null in a player build when no material references the shader).
        private Material GetMaterial() { return config.capsuleMaterial; }
    }
}
