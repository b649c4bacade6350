// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using Courtside.Core;
using Courtside.Core.Wire;
using Skeleton = Courtside.Core.Skeleton;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>
    /// One player's avatar: a retargeted Humanoid, or capsules between the joints (the fallback). Built once per
    /// prefab and reused for other players (<see cref="AvatarManager"/> pools them); materials stay shared, the
    /// player's colour and fade go in a MaterialPropertyBlock. The pose state is shown honestly (Core's PoseHold):
    /// a not-estimated player keeps the last good pose, faded; an implausible pose is faded; no pose = one capsule.
    /// </summary>
    public sealed class PlayerAvatar : MonoBehaviour
    {
        public int PlayerId { get; private set; }
        public PlayerProfile Profile { get; private set; }
        /// <summary>The state drawn last (Unity frame; this avatar's own copy).</summary>
        public PlayerState Current { get { return _current; } }
        /// <summary>True once a state was applied since the last <see cref="Bind"/>.</summary>
        public bool HasState { get; private set; }
        /// <summary>Opacity the pose was drawn with last (1 estimated, faded for held / implausible, 0 no pose).</summary>
        public float PoseAlpha { get; private set; }
        /// <summary>True for the capsule fallback (no Humanoid).</summary>
        public bool IsCapsules { get { return _capsules != null; } }
        public float LastSeen;

        private static readonly HumanBodyBones[] BoneMap =
        {
            HumanBodyBones.Hips, HumanBodyBones.Spine, HumanBodyBones.Neck, HumanBodyBones.LeftUpperArm,
            HumanBodyBones.LeftLowerArm, HumanBodyBones.RightUpperArm, HumanBodyBones.RightLowerArm,
            HumanBodyBones.LeftUpperLeg, HumanBodyBones.LeftLowerLeg, HumanBodyBones.RightUpperLeg,
            HumanBodyBones.RightLowerLeg,
        };
        private static readonly int BaseColorId = Shader.PropertyToID("_BaseColor");
        private static readonly int ColorId = Shader.PropertyToID("_Color");

        private readonly PlayerState _current = new PlayerState();
        private readonly PoseHold _hold = new PoseHold();
        private Animator _animator;
        private Transform[] _bones;
        private Retargeter _retargeter;
        private readonly Quat[] _rotations = new Quat[Retargeter.BoneCount];
        private float _scale = 1f;
        private Transform[] _capsules;
        private Transform _head;
        private Transform _centre;
        private Label _number;
        private AvatarConfig _config;
        private Transform _body;
        private Renderer[] _renderers = new Renderer[0];
        private int[] _slots;   // Humanoid: the material slot of each tinted renderer; null = capsules (whole renderer)
        private Material[] _opaque;
        private MaterialPropertyBlock _block;
        private Color _colour;
        private float _drawnAlpha = -1f;

        /// <summary>Build the body once: a Humanoid from <paramref name="prefab"/>, or capsules.</summary>
        public void Build(GameObject prefab, Material material, AvatarConfig config)
        {
            _config = config;
            _hold.HoldSeconds = config.holdPoseSeconds;
            _hold.FadedAlpha = config.fadedAlpha;
            _block = new MaterialPropertyBlock();
            if (prefab != null) TryHumanoid(prefab);
            if (_retargeter == null) BuildCapsules(material);
            _opaque = new Material[_renderers.Length];
            for (int i = 0; i < _renderers.Length; i++) _opaque[i] = _renderers[i].sharedMaterial;
            if (config.showNumbers)
            {
                var label = new GameObject("Number");
                label.transform.SetParent(transform, false);
                _number = Label.Add(label, 0.3f);
            }
        }

        /// <summary>Give this avatar to a player (a new one, or reused from the pool).</summary>
        public void Bind(int id, PlayerProfile profile, Color colour)
        {
            PlayerId = id;
            HasState = false;
            _hold.Reset();
            _colour = colour;
            _drawnAlpha = -1f;
            SetProfile(profile);
            if (_number != null)
            {
                _number.Text = profile != null ? profile.Number.ToString() : "";
                _number.Color = colour;
            }
        }

        /// <summary>A newer roster entry: re-scale a humanoid to its height (team, colour and number stay).</summary>
        public void SetProfile(PlayerProfile profile)
        {
            Profile = profile;
            if (_retargeter == null || _body == null || _config == null || !_config.scaleToProfileHeight) return;
            _scale = profile != null ? _retargeter.ScaleFor(profile.HeightM) : 1f;
            _body.localScale = Vector3.one * _scale;
        }

        // colour and opacity through a MaterialPropertyBlock (shared materials stay shared); faded capsules use the
        // config's transparent material when there is one, else (and always on a Humanoid) a greyed opaque colour
        private void Tint(float alpha)
        {
            if (Mathf.Approximately(alpha, _drawnAlpha)) return;
            _drawnAlpha = alpha;
            bool faded = alpha < 0.999f;
            Color c = _colour;
            c.a = faded ? alpha : 1f;
            _block.SetColor(BaseColorId, c);
            _block.SetColor(ColorId, c);
            bool swap = _config.fadedMaterial != null && _slots == null;   // Humanoids keep their materials: greyed instead
            if (faded && !swap) { c = Color.Lerp(Color.grey, _colour, alpha); c.a = 1f; _block.SetColor(BaseColorId, c); _block.SetColor(ColorId, c); }
            for (int i = 0; i < _renderers.Length; i++)
            {
                if (swap) _renderers[i].sharedMaterial = faded ? _config.fadedMaterial : _opaque[i];
                if (_slots != null) _renderers[i].SetPropertyBlock(_block, _slots[i]);
                else _renderers[i].SetPropertyBlock(_block);
            }
        }

        private void TryHumanoid(GameObject prefab)
        {
            GameObject body = Instantiate(prefab, transform);
            _body = body.transform;
            body.transform.localPosition = Vector3.zero;
            body.transform.localRotation = Quaternion.identity;
            body.transform.localScale = Vector3.one;
            _animator = body.GetComponentInChildren<Animator>();
            if (_animator == null || !_animator.isHuman)
            {
                Debug.LogWarning("Courtside: prefab '" + prefab.name + "' has no Humanoid Animator; using capsules", prefab);
                Destroy(body);
                return;
            }
            _animator.enabled = false; // we pose the bones ourselves
            _bones = new Transform[BoneMap.Length];
            for (int b = 0; b < BoneMap.Length; b++) _bones[b] = _animator.GetBoneTransform(BoneMap[b]);
            if (_bones[2] == null) _bones[2] = _animator.GetBoneTransform(HumanBodyBones.Head); // Neck is optional
            Transform head = _animator.GetBoneTransform(HumanBodyBones.Head);
            Transform lHand = _animator.GetBoneTransform(HumanBodyBones.LeftHand), rHand = _animator.GetBoneTransform(HumanBodyBones.RightHand);
            Transform lFoot = _animator.GetBoneTransform(HumanBodyBones.LeftFoot), rFoot = _animator.GetBoneTransform(HumanBodyBones.RightFoot);
            foreach (Transform t in _bones) if (t == null) { Debug.LogWarning("Courtside: avatar misses a bone; using capsules", prefab); Destroy(body); return; }
            if (head == null || lHand == null || rHand == null || lFoot == null || rFoot == null) { Destroy(body); return; }
            // bind pose, read once (the avatar facing +Z), in the court root's space: the same space as the joints,
            // so a scaled or rotated court (a table-top court on HoloLens) does not change heights or directions
            Transform space = transform.parent;
            var bind = new Vec3[Skeleton.Count];
            bind[Skeleton.MidHip] = Local(space, _bones[0].position);
            bind[Skeleton.Neck] = Local(space, _bones[2].position);
            bind[Skeleton.Nose] = Local(space, head.position + body.transform.forward * 0.1f * body.transform.lossyScale.y
                                                + body.transform.up * 0.05f * body.transform.lossyScale.y);
            bind[Skeleton.LShoulder] = Local(space, _bones[3].position);
            bind[Skeleton.LElbow] = Local(space, _bones[4].position);
            bind[Skeleton.LWrist] = Local(space, lHand.position);
            bind[Skeleton.RShoulder] = Local(space, _bones[5].position);
            bind[Skeleton.RElbow] = Local(space, _bones[6].position);
            bind[Skeleton.RWrist] = Local(space, rHand.position);
            bind[Skeleton.LHip] = Local(space, _bones[7].position);
            bind[Skeleton.LKnee] = Local(space, _bones[8].position);
            bind[Skeleton.LAnkle] = Local(space, lFoot.position);
            bind[Skeleton.RHip] = Local(space, _bones[9].position);
            bind[Skeleton.RKnee] = Local(space, _bones[10].position);
            bind[Skeleton.RAnkle] = Local(space, rFoot.position);
            var bindRot = new Quat[Retargeter.BoneCount];
            Quaternion toLocal = space != null ? Quaternion.Inverse(space.rotation) : Quaternion.identity;
            for (int b = 0; b < BoneMap.Length; b++) bindRot[b] = (toLocal * _bones[b].rotation).ToCore();
            try
            {
                _retargeter = new Retargeter(bind, bindRot, new[] { _config.smoothingMinCutoff, _config.smoothingBeta });
            }
            catch (System.ArgumentException e)
            {
                Debug.LogWarning("Courtside: cannot retarget '" + prefab.name + "' (" + e.Message + "); using capsules", prefab);
                Destroy(body);
                _animator = null;
                return;
            }
            if (_config.scaleToProfileHeight && Profile != null) _scale = _retargeter.ScaleFor(Profile.HeightM);
            body.transform.localScale = Vector3.one * _scale;
            // tinted renderers: those with a material named like the config says (shared materials stay shared; the
            // colour goes in a MaterialPropertyBlock)
            // (per material slot: a renderer with skin and kit materials gets the colour on its kit slot only)
            string tint = _config.tintMaterialsNamed ?? "";
            var tinted = new System.Collections.Generic.List<Renderer>();
            var slots = new System.Collections.Generic.List<int>();
            if (tint != "-")
                foreach (Renderer r in body.GetComponentsInChildren<Renderer>())
                {
                    Material[] mats = r.sharedMaterials;
                    for (int i = 0; i < mats.Length; i++)
                        if (mats[i] != null && (tint.Length == 0 || mats[i].name.IndexOf(tint, System.StringComparison.OrdinalIgnoreCase) >= 0))
                        {
                            tinted.Add(r);
                            slots.Add(i);
                        }
                }
            _renderers = tinted.ToArray();
            _slots = slots.ToArray();
        }

        private static Vec3 Local(Transform space, Vector3 world)
        {
            return (space != null ? space.InverseTransformPoint(world) : world).ToCore();
        }

        private Transform Primitive(PrimitiveType type, Material material, System.Collections.Generic.List<Renderer> into)
        {
            GameObject c = GameObject.CreatePrimitive(type);
            Destroy(c.GetComponent<Collider>());
            c.transform.SetParent(transform, false);
            Renderer r = c.GetComponent<Renderer>();
            if (material != null) r.sharedMaterial = material;
            into.Add(r);
            return c.transform;
        }

        private void BuildCapsules(Material material)
        {
            var renderers = new System.Collections.Generic.List<Renderer>();
            _capsules = new Transform[Skeleton.Bones.GetLength(0)];
            for (int b = 0; b < _capsules.Length; b++) _capsules[b] = Primitive(PrimitiveType.Capsule, material, renderers);
            _head = Primitive(PrimitiveType.Sphere, material, renderers);
            // a player without a pose: one capsule for the whole body at the box centre
            _centre = Primitive(PrimitiveType.Capsule, material, renderers);
            _renderers = renderers.ToArray();
        }

        /// <summary>Pose the avatar for this frame's state (Unity frame, court root's local space); the state is copied.</summary>
        public void Apply(PlayerState state, float dt)
        {
            _current.CopyFrom(state);
            HasState = true;
            PlayerState s = _current;
            float alpha = _hold.Apply(s, dt);
            PoseAlpha = alpha;
            Tint(alpha > 0f ? alpha : 1f);
            Transform root = transform.parent;
            bool posed = s.Joints != null;
            if (_retargeter != null && posed)
            {
                if (_retargeter.Solve(s.Joints, _rotations, dt))
                {
                    Quaternion parent = root != null ? root.rotation : Quaternion.identity;
                    Vector3 hips = s.Joints[Skeleton.MidHip].ToUnity();
                    _bones[0].position = root != null ? root.TransformPoint(hips) : hips;
                    for (int b = 0; b < _bones.Length; b++) _bones[b].rotation = parent * _rotations[b].ToUnity();
                }
            }
            else if (_capsules != null) PoseCapsules(s, posed);
            if (_number != null)
            {
                Vector3 top = posed ? s.Joints[Skeleton.Nose].ToUnity() + Vector3.up * 0.35f : s.Position.ToUnity() + Vector3.up * 1.3f;
                Transform t = _number.GameObject.transform;
                t.localPosition = top;
                Camera cam = Camera.main;
                if (cam != null) t.rotation = Quaternion.LookRotation(t.position - cam.transform.position);
            }
        }

        private void PoseCapsules(PlayerState s, bool posed)
        {
            for (int b = 0; b < _capsules.Length; b++) _capsules[b].gameObject.SetActive(posed);
            _head.gameObject.SetActive(posed);
            _centre.gameObject.SetActive(!posed);
            if (!posed)
            {
                _centre.localPosition = s.Position.ToUnity();
                _centre.localRotation = Quaternion.identity;
                _centre.localScale = new Vector3(0.45f, 0.9f, 0.45f);
                return;
            }
            float r = _config.capsuleRadius * 2f * (Profile != null && Profile.Build > 0.5f ? Profile.Build : 1f);
            for (int b = 0; b < _capsules.Length; b++)
            {
                Vector3 a = s.Joints[Skeleton.Bones[b, 0]].ToUnity(), c = s.Joints[Skeleton.Bones[b, 1]].ToUnity();
                Vector3 d = c - a;
                float len = d.magnitude;
                _capsules[b].localPosition = (a + c) * 0.5f;
                _capsules[b].localRotation = len > 1e-4f ? Quaternion.FromToRotation(Vector3.up, d / len) : Quaternion.identity;
                _capsules[b].localScale = new Vector3(r, Mathf.Max(len * 0.5f, r * 0.5f), r);
            }
            Vector3 neck = s.Joints[Skeleton.Neck].ToUnity(), nose = s.Joints[Skeleton.Nose].ToUnity();
            _head.localPosition = Vector3.Lerp(neck, nose, 0.6f);
            _head.localScale = Vector3.one * 0.22f;
        }

        /// <summary>World position of the player's head (for the stats panel and the XR seats).</summary>
        public Vector3 HeadWorld()
        {
            if (!HasState) return transform.position;
            Vector3 local = _current.Joints != null ? _current.Joints[Skeleton.Nose].ToUnity() : _current.Position.ToUnity() + Vector3.up * 0.8f;
            return transform.parent != null ? transform.parent.TransformPoint(local) : local;
        }
    }
}
