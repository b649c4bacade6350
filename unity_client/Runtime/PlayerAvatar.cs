// Courtside.Runtime (Unity 2022.3 LTS / Unity 6).
using Courtside.Core;
using Courtside.Core.Wire;
using Skeleton = Courtside.Core.Skeleton;
using UnityEngine;

namespace Courtside.Unity
{
    /// <summary>One player's avatar: a retargeted Humanoid, or capsules between the joints (the fallback).</summary>
    public sealed class PlayerAvatar : MonoBehaviour
    {
        public int PlayerId { get; private set; }
        public PlayerProfile Profile { get; private set; }
        /// <summary>The state drawn last (Unity frame).</summary>
        public PlayerState Current { get; private set; }
        public float LastSeen;

        private static readonly HumanBodyBones[] BoneMap =
        {
            HumanBodyBones.Hips, HumanBodyBones.Spine, HumanBodyBones.Neck, HumanBodyBones.LeftUpperArm,
            HumanBodyBones.LeftLowerArm, HumanBodyBones.RightUpperArm, HumanBodyBones.RightLowerArm,
            HumanBodyBones.LeftUpperLeg, HumanBodyBones.LeftLowerLeg, HumanBodyBones.RightUpperLeg,
            HumanBodyBones.RightLowerLeg,
        };

        private Animator _animator;
        private Transform[] _bones;
        private Retargeter _retargeter;
        private readonly Quat[] _rotations = new Quat[Retargeter.BoneCount];
        private float _scale = 1f;
        private Transform[] _capsules;
        private Transform _head;
        private Transform _centre;
        private TextMesh _number;
        private AvatarConfig _config;
        private Transform _body;

        /// <summary>A newer roster entry: re-scale a humanoid to its height (team, colour and number stay).</summary>
        public void SetProfile(PlayerProfile profile)
        {
            Profile = profile;
            if (_retargeter == null || _body == null || profile == null || !_config.scaleToProfileHeight) return;
            _scale = _retargeter.ScaleFor(profile.HeightM);
            _body.localScale = Vector3.one * _scale;
        }

        public void Init(int id, PlayerProfile profile, GameObject prefab, Material material, Color colour, AvatarConfig config)
        {
            PlayerId = id;
            Profile = profile;
            _config = config;
            if (prefab != null) TryHumanoid(prefab, colour);
            if (_retargeter == null) BuildCapsules(material, colour);
            if (config.showNumbers && profile != null)
            {
                var label = new GameObject("Number");
                label.transform.SetParent(transform, false);
                _number = Labels.Add(label, 0.05f, 64, TextAnchor.MiddleCenter);
                _number.text = profile.Number.ToString();
                _number.color = colour;
            }
        }

        private void TryHumanoid(GameObject prefab, Color colour)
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
            string tint = _config.tintMaterialsNamed ?? "";
            if (tint == "-") return;
            foreach (Renderer r in body.GetComponentsInChildren<Renderer>())
                foreach (Material m in r.materials)   // instances: the prefab's materials stay untouched
                {
                    if (tint.Length > 0 && m.name.IndexOf(tint, System.StringComparison.OrdinalIgnoreCase) < 0) continue;
                    if (m.HasProperty("_BaseColor")) m.SetColor("_BaseColor", colour);
                    else if (m.HasProperty("_Color")) m.color = colour;
                }
        }

        private static Vec3 Local(Transform space, Vector3 world)
        {
            return (space != null ? space.InverseTransformPoint(world) : world).ToCore();
        }

        private void BuildCapsules(Material material, Color colour)
        {
            _capsules = new Transform[Skeleton.Bones.GetLength(0)];
            for (int b = 0; b < _capsules.Length; b++)
            {
                GameObject c = GameObject.CreatePrimitive(PrimitiveType.Capsule);
                Destroy(c.GetComponent<Collider>());
                c.transform.SetParent(transform, false);
                Renderer r = c.GetComponent<Renderer>();
                if (material != null) r.sharedMaterial = material;
                r.material.color = colour;   // (an instance per renderer, tinted)
                _capsules[b] = c.transform;
            }
            GameObject h = GameObject.CreatePrimitive(PrimitiveType.Sphere);
            Destroy(h.GetComponent<Collider>());
            h.transform.SetParent(transform, false);
            if (material != null) h.GetComponent<Renderer>().sharedMaterial = material;
            _head = h.transform;
            // a player without a pose: one capsule for the whole body at the box centre
            GameObject whole = GameObject.CreatePrimitive(PrimitiveType.Capsule);
            Destroy(whole.GetComponent<Collider>());
            whole.transform.SetParent(transform, false);
            Renderer wr = whole.GetComponent<Renderer>();
            if (material != null) wr.sharedMaterial = material;
            wr.material.color = colour;
            _centre = whole.transform;
        }

        /// <summary>Pose the avatar for this frame's state (Unity frame, court root's local space).</summary>
        public void Apply(PlayerState s, float dt)
        {
            Current = s;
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
            else if (_capsules != null)
            {
                for (int b = 0; b < _capsules.Length; b++) _capsules[b].gameObject.SetActive(posed);
                _head.gameObject.SetActive(posed);
                _centre.gameObject.SetActive(!posed);
                if (posed)
                {
                    for (int b = 0; b < _capsules.Length; b++)
                    {
                        Vector3 a = s.Joints[Skeleton.Bones[b, 0]].ToUnity(), c = s.Joints[Skeleton.Bones[b, 1]].ToUnity();
                        Vector3 d = c - a;
                        float len = d.magnitude;
                        _capsules[b].localPosition = (a + c) * 0.5f;
                        _capsules[b].localRotation = len > 1e-4f ? Quaternion.FromToRotation(Vector3.up, d / len) : Quaternion.identity;
                        float r = _config.capsuleRadius * 2f * (Profile != null && Profile.Build > 0.5f ? Profile.Build : 1f);
                        _capsules[b].localScale = new Vector3(r, Mathf.Max(len * 0.5f, r * 0.5f), r);
                    }
                    Vector3 neck = s.Joints[Skeleton.Neck].ToUnity(), nose = s.Joints[Skeleton.Nose].ToUnity();
                    _head.localPosition = Vector3.Lerp(neck, nose, 0.6f);
                    _head.localScale = Vector3.one * 0.22f;
                }
                else
                {
                    _centre.localPosition = s.Position.ToUnity();
                    _centre.localRotation = Quaternion.identity;
                    _centre.localScale = new Vector3(0.45f, 0.9f, 0.45f);
                }
            }
            if (_number != null)
            {
                Vector3 top = posed ? s.Joints[Skeleton.Nose].ToUnity() + Vector3.up * 0.35f : s.Position.ToUnity() + Vector3.up * 1.3f;
                _number.transform.localPosition = top;
                Camera cam = Camera.main;
                if (cam != null) _number.transform.rotation = Quaternion.LookRotation(_number.transform.position - cam.transform.position);
            }
        }

        /// <summary>World position of the player's head (for the stats panel and first-person view).</summary>
        public Vector3 HeadWorld()
        {
            if (Current == null) return transform.position;
            Vector3 local = Current.Joints != null ? Current.Joints[Skeleton.Nose].ToUnity() : Current.Position.ToUnity() + Vector3.up * 0.8f;
            return transform.parent != null ? transform.parent.TransformPoint(local) : local;
        }
    }
}
