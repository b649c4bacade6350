// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using System.Collections.Generic;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>The selected player (followed, shown in the stats panel), shared by the desktop and XR viewers.</summary>
    [AddComponentMenu("Courtside/Player Selection")]
    public sealed class PlayerSelection : MonoBehaviour
    {
        public AvatarManager avatars;
        /// <summary>The selected player id (-1 = none).</summary>
        public int SelectedPlayer = -1;
        private readonly List<int> _ids = new List<int>();

        /// <summary>The selected player's avatar when it is on court, else null.</summary>
        public PlayerAvatar Selected
        {
            get
            {
                PlayerAvatar a;
                if (avatars != null && SelectedPlayer >= 0 && avatars.Avatars.TryGetValue(SelectedPlayer, out a) && a != null && a.HasState)
                    return a;
                return null;
            }
        }

        /// <summary>Select the next player in id order; returns the id (-1 when nobody is on court).</summary>
        public int Next()
        {
            if (avatars == null || avatars.Avatars.Count == 0) return SelectedPlayer = -1;
            _ids.Clear();
            foreach (int id in avatars.Avatars.Keys) _ids.Add(id);
            _ids.Sort();
            int i = _ids.IndexOf(SelectedPlayer);
            SelectedPlayer = _ids[(i + 1) % _ids.Count];
            return SelectedPlayer;
        }
    }
}
