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
    /// the player has no pose; team colour and shirt number from the roster. Avatars of players who left are
    /// deactivated and pooled (per prefab) for the next player: no GameObject churn on id changes.
    /// </summary>
    [AddComponentMenu("Courtside/Avatar Manager")]
    public sealed class AvatarManager : MonoBehaviour
    {
        public CourtsideConnection connection;
        [Tooltip("Prefabs, colours, materials, smoothing; empty = capsules with default settings")]
        public AvatarConfig config;
        [Tooltip("Parent of the avatars (the court origin); empty = this transform")]
        public Transform courtRoot;

        /// <summary>Avatars by player id.</summary>
        public readonly Dictionary<int, PlayerAvatar> Avatars = new Dictionary<int, PlayerAvatar>();
        /// <summary>Avatars made so far (pool misses) and reused from the pool.</summary>
        public int Created, Reused;
        private readonly List<int> _gone = new List<int>();
        private readonly Dictionary<int, Stack<PlayerAvatar>> _pool = new Dictionary<int, Stack<PlayerAvatar>>();
        private readonly Dictionary<PlayerAvatar, int> _poolKey = new Dictionary<PlayerAvatar, int>();
        private AvatarConfig _default;

        /// <summary>The config in use: the assigned one, or a default (capsules) when none is assigned.</summary>
        public AvatarConfig Config
        {
            get
            {
                if (config != null) return config;
                if (_default == null) _default = ScriptableObject.CreateInstance<AvatarConfig>();
                return _default;
            }
        }

        private void Awake()
        {
            if (courtRoot == null) courtRoot = transform;
        }

        private void Update()
        {
            if (connection == null) return;
            AvatarConfig cfg = Config;
            float now = Time.time;
            foreach (KeyValuePair<int, PlayerState> kv in connection.Players)
            {
                PlayerAvatar a;
                if (!Avatars.TryGetValue(kv.Key, out a) || a == null)
                {
                    a = Acquire(kv.Key, cfg);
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
                if (kv.Value == null || now - kv.Value.LastSeen > cfg.removeAfterSeconds) _gone.Add(kv.Key);
            for (int i = 0; i < _gone.Count; i++)
            {
                PlayerAvatar a = Avatars[_gone[i]];
                Avatars.Remove(_gone[i]);
                if (a != null) Release(a);
            }
        }

        private PlayerAvatar Acquire(int id, AvatarConfig cfg)
        {
            PlayerProfile profile;
            connection.Roster.TryGetValue(id, out profile);
            int team = profile != null ? (int)profile.Team : -1;
            Color colour = cfg.ColourFor(team);
            if (profile != null && cfg.useRosterKitColours) colour = UnityConvert.Rgb(profile.KitRgb, colour);
            GameObject prefab = cfg.PrefabFor(team);
            int key = prefab != null ? prefab.GetInstanceID() : 0;
            Stack<PlayerAvatar> stack;
            PlayerAvatar avatar = null;
            if (_pool.TryGetValue(key, out stack))
                while (stack.Count > 0 && avatar == null) avatar = stack.Pop();
            if (avatar != null)
            {
                avatar.gameObject.SetActive(true);
                Reused++;
            }
            else
            {
                var go = new GameObject("Player");
                go.transform.SetParent(courtRoot, false);
                avatar = go.AddComponent<PlayerAvatar>();
                avatar.Build(prefab, cfg.capsuleMaterial, cfg);
                _poolKey[avatar] = key;
                Created++;
            }
            avatar.Bind(id, profile, colour);
            return avatar;
        }

        private void Release(PlayerAvatar a)
        {
            a.gameObject.SetActive(false);
            int key;
            if (!_poolKey.TryGetValue(a, out key)) { Destroy(a.gameObject); return; }
            Stack<PlayerAvatar> stack;
            if (!_pool.TryGetValue(key, out stack)) _pool[key] = stack = new Stack<PlayerAvatar>();
            stack.Push(a);
        }

        /// <summary>Avatars waiting in the pool.</summary>
        public int Pooled
        {
            get
            {
                int n = 0;
                foreach (KeyValuePair<int, Stack<PlayerAvatar>> kv in _pool) n += kv.Value.Count;
                return n;
            }
        }
    }
}
