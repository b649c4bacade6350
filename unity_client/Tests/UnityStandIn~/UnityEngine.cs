// NOT UnityEngine. A hand-written stand-in for the few UnityEngine types Runtime/ and Samples~/ use, with the
// signatures we believe Unity has, so `Tests/run.sh typecheck` can catch C# mistakes (typos, types, missing
// members of our own code) without a Unity editor. It proves nothing about Unity's real API: a member missing
// here was added by hand and may be wrong there. The folder ends in "~" so Unity never imports it.
using System;
namespace UnityEngine {
public class Object { public string name; public static void Destroy(Object o){} public static T Instantiate<T>(T o, Transform p) where T:Object { return o; } public static implicit operator bool(Object o){return o!=null;} }
public class Component : Object { public Transform transform; public GameObject gameObject; public T GetComponent<T>(){return default(T);} public T GetComponentInChildren<T>(){return default(T);} public T[] GetComponentsInChildren<T>(){return null;} }
public class Behaviour : Component { public bool enabled; }
public class MonoBehaviour : Behaviour { }
public class ScriptableObject : Object { public static T CreateInstance<T>() where T:ScriptableObject { return null; } }
public sealed class GameObject : Object { public GameObject(string n){} public Transform transform; public T AddComponent<T>() where T:Component {return null;} public T GetComponent<T>(){return default(T);} public T[] GetComponentsInChildren<T>(){return null;} public T GetComponentInChildren<T>(){return default(T);} public static GameObject CreatePrimitive(PrimitiveType t){return null;} public void SetActive(bool b){} }
public enum PrimitiveType { Sphere, Capsule, Cylinder, Cube, Plane, Quad }
public class Transform : Component, System.Collections.IEnumerable { public Vector3 position, localPosition, localScale, forward, up, right, eulerAngles; public Quaternion rotation, localRotation; public Transform parent; public int childCount; public Transform GetChild(int i){return null;} public void SetParent(Transform p, bool w){} public Vector3 TransformPoint(Vector3 v){return v;} public Vector3 InverseTransformPoint(Vector3 v){return v;} public Vector3 lossyScale; public void SetPositionAndRotation(Vector3 p, Quaternion q){} public void RotateAround(Vector3 p, Vector3 a, float d){} public System.Collections.IEnumerator GetEnumerator(){return null;} }
public struct Vector3 { public float x,y,z; public Vector3(float a,float b,float c){x=a;y=b;z=c;} public static Vector3 zero, one, up, right, forward; public float magnitude { get { return 0; } } public static Vector3 operator+(Vector3 a,Vector3 b){return a;} public static Vector3 operator-(Vector3 a,Vector3 b){return a;} public static Vector3 operator*(Vector3 a,float b){return a;} public static Vector3 operator*(float b,Vector3 a){return a;} public static Vector3 operator/(Vector3 a,float b){return a;} public static Vector3 Lerp(Vector3 a,Vector3 b,float t){return a;} }
public struct Vector2 { public float x,y; public Vector2(float a,float b){x=a;y=b;} public static Vector2 zero; public static Vector2 operator*(Vector2 a,float b){return a;} }
public struct Quaternion { public float x,y,z,w; public Quaternion(float a,float b,float c,float d){x=a;y=b;z=c;w=d;} public static Quaternion identity; public Vector3 eulerAngles { get { return default(Vector3); } } public static Quaternion operator*(Quaternion a,Quaternion b){return a;} public static Quaternion Euler(float a,float b,float c){return identity;} public static Quaternion Inverse(Quaternion q){return q;} public static Quaternion LookRotation(Vector3 f){return identity;} public static Quaternion FromToRotation(Vector3 a,Vector3 b){return identity;} }
public struct Color { public Color(float r,float g,float b,float a=1f){} public static Color white, grey, black; }
public struct Rect { public Rect(float a,float b,float c,float d){} }
public class Material : Object { public Material(Shader s){} public Color color; public bool HasProperty(string n){return true;} public void SetColor(string n, Color c){} }
public class Shader : Object { public static Shader Find(string n){return null;} }
public class Renderer : Component { public Material material; public Material sharedMaterial; public Material[] materials; }
public class Collider : Component {}
public class Camera : Behaviour { public static Camera main; }
public class Animator : Behaviour { public bool isHuman; public Transform GetBoneTransform(HumanBodyBones b){return null;} }
public enum HumanBodyBones { Hips, Spine, Neck, Head, LeftUpperArm, LeftLowerArm, LeftHand, RightUpperArm, RightLowerArm, RightHand, LeftUpperLeg, LeftLowerLeg, LeftFoot, RightUpperLeg, RightLowerLeg, RightFoot }
public class TextMesh : Component { public Font font; public string text; public TextAnchor anchor; public float characterSize; public int fontSize; public Color color; }
public enum TextAnchor { MiddleCenter, LowerLeft }
public class LineRenderer : Renderer { public bool useWorldSpace; public int positionCount; public float widthMultiplier; public LineAlignment alignment; public Color startColor, endColor; public void SetPosition(int i, Vector3 v){} }
public enum LineAlignment { View, TransformZ }
public static class Time { public static float time, deltaTime; }
public static class Debug { public static void Log(object o){} public static void LogWarning(object o){} public static void LogWarning(object o, Object c){} public static void LogError(object o){} public static void LogError(object o, Object c){} }
public static class Mathf { public static float Max(float a,float b){return a;} public static float Clamp01(float a){return a;} public static float Abs(float a){return a;} public static float Pow(float a,float b){return a;} public static bool Approximately(float a,float b){return true;} }
public static class Screen { public static int width, height; }
public class GUIStyle {} public class GUISkin { public GUIStyle box; }
public static class GUI { public static GUISkin skin; }
public class GUILayoutOption {}
public static class GUILayout { public static void BeginArea(Rect r, GUIStyle s){} public static void EndArea(){} public static void BeginHorizontal(){} public static void EndHorizontal(){} public static bool Button(string t, params GUILayoutOption[] o){return false;} public static float HorizontalSlider(float v,float a,float b){return v;} public static void Label(string t, params GUILayoutOption[] o){} public static bool Toggle(bool v,string t, params GUILayoutOption[] o){return v;} public static GUILayoutOption Width(float w){return null;} }
public class Event { public static Event current; public EventType type; }
public enum EventType { MouseUp }
public enum KeyCode { Tab, N, D, A, E, Q, W, S, LeftShift }
public static class Input { public static bool GetKeyDown(KeyCode k){return false;} public static bool GetKey(KeyCode k){return false;} public static Vector2 mouseScrollDelta; public static bool GetMouseButton(int b){return false;} public static float GetAxis(string a){return 0;} }
public class TooltipAttribute : Attribute { public TooltipAttribute(string s){} }
public class RangeAttribute : Attribute { public RangeAttribute(float a, float b){} }
public class AddComponentMenu : Attribute { public AddComponentMenu(string s){} }
public class DefaultExecutionOrder : Attribute { public DefaultExecutionOrder(int o){} }
public class CreateAssetMenuAttribute : Attribute { public string menuName, fileName; }
}
namespace UnityEngine.XR {
public static class XRSettings { public static bool isDeviceActive; }
[Flags] public enum InputDeviceCharacteristics { None=0, Controller=1, Right=2, Left=4, HandTracking=8 }
public struct InputFeatureUsage<T> {}
public static class CommonUsages { public static InputFeatureUsage<UnityEngine.Vector2> primary2DAxis; public static InputFeatureUsage<bool> primaryButton, secondaryButton, triggerButton; }
public struct InputDevice { public bool TryGetFeatureValue(InputFeatureUsage<UnityEngine.Vector2> u, out UnityEngine.Vector2 v){v=default(UnityEngine.Vector2);return false;} public bool TryGetFeatureValue(InputFeatureUsage<bool> u, out bool v){v=false;return false;} }
public static class InputDevices { public static void GetDevicesWithCharacteristics(InputDeviceCharacteristics c, System.Collections.Generic.List<InputDevice> l){} }
}
namespace UnityEngine {
public class Font : Object { public Material material; }
public class MeshRenderer : Renderer { }
public static class Resources { public static T GetBuiltinResource<T>(string p) where T:Object { return null; } }
}
