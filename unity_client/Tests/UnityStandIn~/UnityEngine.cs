// NOT UnityEngine. A stand-in for the UnityEngine types Runtime/, Samples~/ and Editor/ use, written by hand with
// the signatures of Unity 2022.3's API (spot-checked against Unity's published C# reference source), so that
// `Tests/run.sh typecheck` compiles the package here and a typo or a wrong member cannot hide, and so that
// `Tests/run.sh runtime` can run MonoBehaviour logic (GameObjects, components, transforms, the Awake / OnEnable /
// Start / Update / LateUpdate order) without an editor. It proves nothing about rendering, physics, XR devices or
// Unity's exact behaviour; the folder ends in "~" so Unity never imports it. Maths delegates to Courtside.Core.
using System;
using System.Collections.Generic;
using System.Reflection;
using Courtside.Core;

namespace UnityEngine
{
    /// <summary>The stand-in's player loop: components, messages, logs.</summary>
    public static class StandInEngine
    {
        internal static readonly List<MonoBehaviour> Behaviours = new List<MonoBehaviour>();
        internal static readonly List<GameObject> Objects = new List<GameObject>();
        /// <summary>Exceptions thrown by messages (Unity logs them and goes on; so does the stand-in).</summary>
        public static readonly List<Exception> Exceptions = new List<Exception>();
        public static readonly List<string> Errors = new List<string>();
        public static readonly List<string> Warnings = new List<string>();
        private static int _ids;
        internal static int NextId() { return ++_ids; }

        public static void Reset()
        {
            Behaviours.Clear(); Objects.Clear(); Exceptions.Clear(); Errors.Clear(); Warnings.Clear();
            Camera.main = null; Time.time = 0f; Time.deltaTime = 0f; PlayerPrefs.DeleteAll();
            UnityEngine.XR.XRSettings.isDeviceActive = false;
        }

        internal static void Send(Object target, string message, params object[] args)
        {
            MethodInfo m = target.GetType().GetMethod(message, BindingFlags.Instance | BindingFlags.Public | BindingFlags.NonPublic);
            if (m == null || m.GetParameters().Length != args.Length) return;
            try { m.Invoke(target, args); }
            catch (TargetInvocationException e) { Exceptions.Add(e.InnerException ?? e); }
        }

        /// <summary>One frame: Start (first time), Update, then LateUpdate on every active, enabled behaviour.</summary>
        public static void Tick(float dt)
        {
            Time.deltaTime = dt; Time.unscaledDeltaTime = dt; Time.time += dt; Time.unscaledTime += dt;
            var live = new List<MonoBehaviour>(Behaviours);
            live.Sort((a, b) => Order(a).CompareTo(Order(b)));
            foreach (MonoBehaviour b in live)
                if (b.isActiveAndEnabled && !b.Started) { b.Started = true; Send(b, "Start"); }
            foreach (MonoBehaviour b in live) if (b.isActiveAndEnabled && !b.Destroyed) Send(b, "Update");
            foreach (MonoBehaviour b in live) if (b.isActiveAndEnabled && !b.Destroyed) Send(b, "LateUpdate");
        }

        private static int Order(MonoBehaviour b)
        {
            var a = (DefaultExecutionOrder)Attribute.GetCustomAttribute(b.GetType(), typeof(DefaultExecutionOrder));
            return a != null ? a.order : 0;
        }

        /// <summary>Every live GameObject (for assertions).</summary>
        public static IEnumerable<GameObject> AllObjects() { return Objects.FindAll(o => !o.Destroyed); }
    }

    public class Object
    {
        private string _name = "";
        internal bool Destroyed;
        private readonly int _id = StandInEngine.NextId();
        public virtual string name { get { return _name; } set { _name = value; } }
        public int GetInstanceID() { return _id; }
        public static void Destroy(Object o)
        {
            if (o == null || o.Destroyed) return;
            var go = o as GameObject;
            if (go != null) { go.DestroyAll(); return; }
            var c = o as Component;
            if (c != null && c.gameObject != null) c.gameObject.RemoveComponent(c);
            o.Destroyed = true;
        }
        public static void DestroyImmediate(Object o) { Destroy(o); }
        public static T Instantiate<T>(T original, Transform parent) where T : Object
        {
            var go = original as GameObject;
            if (go == null) throw new NotSupportedException("the stand-in instantiates GameObjects only");
            var copy = new GameObject(go.name + "(Clone)");
            copy.transform.SetParent(parent, false);
            return copy as T;
        }
        public static T FindFirstObjectByType<T>() where T : Object
        {
            foreach (GameObject g in StandInEngine.Objects)
                if (!g.Destroyed) { T c = g.GetComponent<T>(); if (c != null) return c; }
            return null;
        }
        public static bool operator ==(Object a, Object b)
        {
            bool an = ReferenceEquals(a, null) || a.Destroyed, bn = ReferenceEquals(b, null) || b.Destroyed;
            if (an || bn) return an && bn;
            return ReferenceEquals(a, b);
        }
        public static bool operator !=(Object a, Object b) { return !(a == b); }
        public static implicit operator bool(Object o) { return o != null; }
        public override bool Equals(object o) { return ReferenceEquals(this, o); }
        public override int GetHashCode() { return _id; }
    }

    public class Component : Object
    {
        public GameObject gameObject { get; internal set; }
        public Transform transform { get { return gameObject.transform; } }
        public override string name { get { return gameObject.name; } set { gameObject.name = value; } }
        public T GetComponent<T>() { return gameObject.GetComponent<T>(); }
        public T GetComponentInChildren<T>() { return gameObject.GetComponentInChildren<T>(); }
        public T[] GetComponentsInChildren<T>() { return gameObject.GetComponentsInChildren<T>(); }
    }

    public class Behaviour : Component
    {
        private bool _enabled = true;
        public bool enabled
        {
            get { return _enabled; }
            set
            {
                if (_enabled == value) return;
                _enabled = value;
                if (gameObject.activeInHierarchy) StandInEngine.Send(this, value ? "OnEnable" : "OnDisable");
            }
        }
        public bool isActiveAndEnabled { get { return _enabled && !Destroyed && gameObject.activeInHierarchy; } }
    }

    public class MonoBehaviour : Behaviour { internal bool Started; }

    public class ScriptableObject : Object
    {
        public static T CreateInstance<T>() where T : ScriptableObject { return (T)Activator.CreateInstance(typeof(T), true); }
    }

    public sealed class GameObject : Object
    {
        private readonly List<Component> _components = new List<Component>();
        private bool _active = true;
        public Transform transform { get; private set; }
        public string tag = "Untagged";

        public GameObject() : this("New Game Object") { }
        public GameObject(string name)
        {
            this.name = name;
            transform = new Transform();
            transform.gameObject = this;
            _components.Add(transform);
            StandInEngine.Objects.Add(this);
        }

        public bool activeSelf { get { return _active; } }
        public bool activeInHierarchy
        {
            get { return _active && !Destroyed && (transform.parent == null || transform.parent.gameObject.activeInHierarchy); }
        }

        public void SetActive(bool value)
        {
            if (_active == value) return;
            bool before = activeInHierarchy;
            _active = value;
            if (before != activeInHierarchy) Broadcast(activeInHierarchy ? "OnEnable" : "OnDisable");
        }

        private void Broadcast(string message)
        {
            foreach (Component c in _components.ToArray()) { var b = c as Behaviour; if (b != null && b.enabled) StandInEngine.Send(b, message); }
            foreach (Transform t in transform.Children.ToArray()) if (t.gameObject.activeSelf) t.gameObject.Broadcast(message);
        }

        public T AddComponent<T>() where T : Component
        {
            var c = (T)Activator.CreateInstance(typeof(T), true);
            c.gameObject = this;
            _components.Add(c);
            var mb = c as MonoBehaviour;
            if (mb != null)
            {
                StandInEngine.Behaviours.Add(mb);
                if (activeInHierarchy) { StandInEngine.Send(mb, "Awake"); if (mb.enabled && !mb.Destroyed) StandInEngine.Send(mb, "OnEnable"); }
            }
            if (c is MeshRenderer || c is LineRenderer) { }
            return c;
        }

        public T GetComponent<T>()
        {
            foreach (Component c in _components) if (c is T && !c.Destroyed) return (T)(object)c;
            return default(T);
        }

        public T GetComponentInChildren<T>()
        {
            T here = GetComponent<T>();
            if (here != null) return here;
            foreach (Transform t in transform.Children) { T c = t.gameObject.GetComponentInChildren<T>(); if (c != null) return c; }
            return default(T);
        }

        public T[] GetComponentsInChildren<T>()
        {
            var all = new List<T>();
            Collect(all);
            return all.ToArray();
        }

        private void Collect<T>(List<T> into)
        {
            foreach (Component c in _components) if (c is T && !c.Destroyed) into.Add((T)(object)c);
            foreach (Transform t in transform.Children) t.gameObject.Collect(into);
        }

        internal void RemoveComponent(Component c)
        {
            var mb = c as MonoBehaviour;
            if (mb != null) { StandInEngine.Send(mb, "OnDestroy"); StandInEngine.Behaviours.Remove(mb); }
            _components.Remove(c);
        }

        internal void DestroyAll()
        {
            foreach (Transform t in transform.Children.ToArray()) t.gameObject.DestroyAll();
            foreach (Component c in _components.ToArray()) { if (c is MonoBehaviour) RemoveComponent(c); c.Destroyed = true; }
            if (transform.parent != null) transform.parent.Children.Remove(transform);
            Destroyed = true;
        }

        public static GameObject CreatePrimitive(PrimitiveType type)
        {
            var go = new GameObject(type.ToString());
            go.AddComponent<MeshFilter>();
            go.AddComponent<MeshRenderer>();
            go.AddComponent<Collider>();
            return go;
        }
    }

    public enum PrimitiveType { Sphere, Capsule, Cylinder, Cube, Plane, Quad }

    public class Transform : Component, System.Collections.IEnumerable
    {
        internal readonly List<Transform> Children = new List<Transform>();
        private Transform _parent;
        public Vector3 localPosition = Vector3.zero;
        public Quaternion localRotation = Quaternion.identity;
        public Vector3 localScale = Vector3.one;

        public Transform parent { get { return _parent; } set { SetParent(value, true); } }
        public int childCount { get { return Children.Count; } }
        public Transform GetChild(int i) { return Children[i]; }

        public void SetParent(Transform p, bool worldPositionStays)
        {
            Vector3 wp = position;
            Quaternion wr = rotation;
            if (_parent != null) _parent.Children.Remove(this);
            _parent = p;
            if (p != null) p.Children.Add(this);
            if (worldPositionStays) { position = wp; rotation = wr; }
        }

        public Quaternion rotation
        {
            get { return _parent != null ? _parent.rotation * localRotation : localRotation; }
            set { localRotation = _parent != null ? Quaternion.Inverse(_parent.rotation) * value : value; }
        }

        public Vector3 position
        {
            get { return _parent != null ? _parent.TransformPoint(localPosition) : localPosition; }
            set { localPosition = _parent != null ? _parent.InverseTransformPoint(value) : value; }
        }

        public Vector3 lossyScale
        {
            get
            {
                Vector3 p = _parent != null ? _parent.lossyScale : Vector3.one;
                return new Vector3(p.x * localScale.x, p.y * localScale.y, p.z * localScale.z);
            }
        }

        public Vector3 eulerAngles { get { return rotation.eulerAngles; } set { rotation = Quaternion.Euler(value.x, value.y, value.z); } }
        public Vector3 forward { get { return rotation * Vector3.forward; } }
        public Vector3 up { get { return rotation * Vector3.up; } }
        public Vector3 right { get { return rotation * Vector3.right; } }

        public Vector3 TransformPoint(Vector3 v)
        {
            Vector3 s = new Vector3(v.x * localScale.x, v.y * localScale.y, v.z * localScale.z);
            Vector3 p = localRotation * s + localPosition;
            return _parent != null ? _parent.TransformPoint(p) : p;
        }

        public Vector3 InverseTransformPoint(Vector3 w)
        {
            Vector3 p = _parent != null ? _parent.InverseTransformPoint(w) : w;
            Vector3 r = Quaternion.Inverse(localRotation) * (p - localPosition);
            return new Vector3(r.x / localScale.x, r.y / localScale.y, r.z / localScale.z);
        }

        public void SetPositionAndRotation(Vector3 p, Quaternion q) { position = p; rotation = q; }
        public void RotateAround(Vector3 point, Vector3 axis, float deg)
        {
            Quaternion q = Quaternion.AngleAxis(deg, axis);
            position = point + q * (position - point);
            rotation = q * rotation;
        }
        public System.Collections.IEnumerator GetEnumerator() { return Children.ToArray().GetEnumerator(); }
    }

    public class Shader : Object
    {
        private static readonly Dictionary<string, int> Ids = new Dictionary<string, int>();
        public static Shader Find(string n) { return null; }
        public static int PropertyToID(string n) { int id; if (!Ids.TryGetValue(n, out id)) Ids[n] = id = Ids.Count + 1; return id; }
    }

    public class Material : Object
    {
        public Material(Shader s) { }
        public Material(Material m) { }
        public Color color;
        public bool HasProperty(string n) { return true; }
        public void SetColor(string n, Color c) { }
        public void SetColor(int id, Color c) { }
    }

    public sealed class MaterialPropertyBlock
    {
        public readonly Dictionary<int, Color> Colors = new Dictionary<int, Color>();
        public void SetColor(int id, Color c) { Colors[id] = c; }
        public void SetColor(string n, Color c) { Colors[Shader.PropertyToID(n)] = c; }
        public void Clear() { Colors.Clear(); }
    }

    public class Mesh : Object { public Vector3[] vertices; public Color[] colors; public int[] triangles; }
    public class MeshFilter : Component { public Mesh sharedMesh, mesh; }

    public class Renderer : Component
    {
        private Material _shared;
        public int InstancedMaterials;   // stand-in only: how often .material made an instance
        public Material sharedMaterial { get { return _shared; } set { _shared = value; } }
        public Material[] sharedMaterials { get { return new[] { _shared }; } set { _shared = value.Length > 0 ? value[0] : null; } }
        public Material material { get { InstancedMaterials++; return _shared = new Material((Shader)null); } set { _shared = value; } }
        public Material[] materials { get { InstancedMaterials++; return new[] { material }; } set { } }
        public readonly MaterialPropertyBlock Block = new MaterialPropertyBlock();
        private bool _hasBlock;
        public bool HasPropertyBlock() { return _hasBlock; }
        public void SetPropertyBlock(MaterialPropertyBlock b, int materialIndex) { SetPropertyBlock(b); }
        public void SetPropertyBlock(MaterialPropertyBlock b) { _hasBlock = true; Block.Colors.Clear(); foreach (var kv in b.Colors) Block.Colors[kv.Key] = kv.Value; }
        public bool enabled = true;
    }

    public class MeshRenderer : Renderer { }
    public class Collider : Component { }

    public enum CameraClearFlags { Skybox = 1, SolidColor = 2, Depth = 3, Nothing = 4 }
    public class Camera : Behaviour
    {
        public static Camera main;
        public CameraClearFlags clearFlags;
        public Color backgroundColor;
        public float nearClipPlane = 0.3f;
    }

    public class Animator : Behaviour { public bool isHuman; public Transform GetBoneTransform(HumanBodyBones b) { return null; } }
    public enum HumanBodyBones { Hips, Spine, Neck, Head, LeftUpperArm, LeftLowerArm, LeftHand, RightUpperArm, RightLowerArm, RightHand, LeftUpperLeg, LeftLowerLeg, LeftFoot, RightUpperLeg, RightLowerLeg, RightFoot }

    public class Font : Object { public Material material; }
    public class TextMesh : Component { public Font font; public string text; public TextAnchor anchor; public float characterSize; public int fontSize; public Color color; }
    public enum TextAnchor { UpperLeft, UpperCenter, UpperRight, MiddleLeft, MiddleCenter, MiddleRight, LowerLeft, LowerCenter, LowerRight }
    public class LineRenderer : Renderer
    {
        public bool useWorldSpace; public int positionCount; public float widthMultiplier; public LineAlignment alignment;
        public Color startColor, endColor;
        public void SetPosition(int i, Vector3 v) { }
    }
    public enum LineAlignment { View, TransformZ }

    public static class Time { public static float time, deltaTime, unscaledTime, unscaledDeltaTime; }
    public static class Resources { public static T GetBuiltinResource<T>(string p) where T : Object { return null; } }

    public static class Debug
    {
        public static void Log(object o) { }
        public static void Log(object o, Object c) { }
        public static void LogWarning(object o) { StandInEngine.Warnings.Add(o.ToString()); }
        public static void LogWarning(object o, Object c) { StandInEngine.Warnings.Add(o.ToString()); }
        public static void LogError(object o) { StandInEngine.Errors.Add(o.ToString()); }
        public static void LogError(object o, Object c) { StandInEngine.Errors.Add(o.ToString()); }
    }

    public static class Mathf
    {
        public const float PI = (float)Math.PI;
        public static float Max(float a, float b) { return Math.Max(a, b); }
        public static float Min(float a, float b) { return Math.Min(a, b); }
        public static float Abs(float a) { return Math.Abs(a); }
        public static float Clamp01(float a) { return a < 0 ? 0 : a > 1 ? 1 : a; }
        public static float Pow(float a, float b) { return (float)Math.Pow(a, b); }
        public static float Sin(float a) { return (float)Math.Sin(a); }
        public static float Cos(float a) { return (float)Math.Cos(a); }
        public static bool Approximately(float a, float b) { return Math.Abs(a - b) < 1e-6f * Math.Max(1f, Math.Max(Math.Abs(a), Math.Abs(b))); }
    }

    public static class PlayerPrefs
    {
        private static readonly Dictionary<string, string> Store = new Dictionary<string, string>();
        public static string GetString(string k, string d) { string v; return Store.TryGetValue(k, out v) ? v : d; }
        public static void SetString(string k, string v) { Store[k] = v; }
        public static bool HasKey(string k) { return Store.ContainsKey(k); }
        public static void Save() { }
        public static void DeleteAll() { Store.Clear(); }
    }

    public enum TouchScreenKeyboardType { Default = 0, URL = 3 }
    public class TouchScreenKeyboard
    {
        public enum Status { Visible, Done, Canceled, LostFocus }
        public static bool isSupported { get { return false; } }
        public string text { get; set; }
        public Status status { get { return Status.Visible; } }
        public static TouchScreenKeyboard Open(string text, TouchScreenKeyboardType keyboardType, bool autocorrection, bool multiline,
                                               bool secure, bool alert, string textPlaceholder) { return new TouchScreenKeyboard { text = text }; }
    }

    public static class Screen { public static int width = 1920, height = 1080; }
    public class GUIStyle { }
    public class GUISkin { public GUIStyle box = new GUIStyle(); }
    public static class GUI { public static GUISkin skin = new GUISkin(); }
    public class GUILayoutOption { }
    public static class GUILayout
    {
        public static void BeginArea(Rect r) { }
        public static void BeginArea(Rect r, GUIStyle s) { }
        public static void EndArea() { }
        public static void BeginHorizontal(params GUILayoutOption[] o) { }
        public static void EndHorizontal() { }
        public static bool Button(string t, params GUILayoutOption[] o) { return false; }
        public static float HorizontalSlider(float v, float a, float b, params GUILayoutOption[] o) { return v; }
        public static void Label(string t, params GUILayoutOption[] o) { }
        public static string TextField(string t, params GUILayoutOption[] o) { return t; }
        public static bool Toggle(bool v, string t, params GUILayoutOption[] o) { return v; }
        public static GUILayoutOption Width(float w) { return new GUILayoutOption(); }
    }
    public class Event { public static Event current = new Event(); public EventType type; }
    public enum EventType { MouseDown = 0, MouseUp = 1 }
    public enum KeyCode { None = 0, Tab = 9, Space = 32, A = 97, D = 100, E = 101, F = 102, N = 110, Q = 113, S = 115, W = 119, LeftShift = 304 }
    public static class Input
    {
        public static bool GetKeyDown(KeyCode k) { return false; }
        public static bool GetKey(KeyCode k) { return false; }
        public static Vector2 mouseScrollDelta;
        public static bool GetMouseButton(int b) { return false; }
        public static bool GetMouseButtonDown(int b) { return false; }
        public static float GetAxis(string a) { return 0; }
    }

    public enum ColorSpace { Uninitialized = -1, Gamma = 0, Linear = 1 }

    [AttributeUsage(AttributeTargets.Field)] public class TooltipAttribute : Attribute { public TooltipAttribute(string s) { } }
    [AttributeUsage(AttributeTargets.Field)] public class RangeAttribute : Attribute { public RangeAttribute(float a, float b) { } }
    [AttributeUsage(AttributeTargets.Field)] public class SerializeField : Attribute { }
    [AttributeUsage(AttributeTargets.Class)] public class AddComponentMenu : Attribute { public AddComponentMenu(string s) { } }
    [AttributeUsage(AttributeTargets.Class)] public class DefaultExecutionOrder : Attribute { public int order; public DefaultExecutionOrder(int o) { order = o; } }
    [AttributeUsage(AttributeTargets.Class)] public class CreateAssetMenuAttribute : Attribute { public string menuName, fileName; }
}

namespace UnityEngine.Rendering
{
    public enum GraphicsDeviceType { Direct3D11 = 2, OpenGLES3 = 11, Vulkan = 21 }
}

namespace UnityEngine.XR
{
    public static class XRSettings { public static bool isDeviceActive; public static bool enabled; }
}
