// NOT NUnit / the Unity Test Framework: the few attributes and asserts Tests/Runtime and Tests/Editor use, so that the
// same test sources compile and run under mono (Tests/StandIn~/NUnitRunner.cs runs them through the UnityEngine
// stand-in: each `yield return null` of a [UnityTest] is one StandInEngine.Tick).
using System;

namespace NUnit.Framework
{
    [AttributeUsage(AttributeTargets.Method)] public sealed class TestAttribute : Attribute { }
    [AttributeUsage(AttributeTargets.Method)] public sealed class SetUpAttribute : Attribute { }
    [AttributeUsage(AttributeTargets.Method)] public sealed class TearDownAttribute : Attribute { }

    public sealed class AssertionException : Exception { public AssertionException(string m) : base(m) { } }

    public static class Assert
    {
        private static void Fail(string what, string message) { throw new AssertionException((message ?? "") + ": " + what); }
        public static void AreEqual(object expected, object actual, string message = null)
        {
            if (!Equals(expected, actual) && !(IsNumber(expected) && IsNumber(actual) && Convert.ToDouble(expected) == Convert.ToDouble(actual)))
                Fail("expected " + expected + ", got " + actual, message);
        }
        public static void AreEqual(float expected, float actual, float delta, string message = null)
        {
            if (!(Math.Abs(expected - actual) <= delta)) Fail("expected " + expected + " ± " + delta + ", got " + actual, message);
        }
        public static void AreSame(object expected, object actual, string message = null) { if (!ReferenceEquals(expected, actual)) Fail("not the same object", message); }
        public static void IsTrue(bool c, string message = null) { if (!c) Fail("expected true", message); }
        public static void IsFalse(bool c, string message = null) { if (c) Fail("expected false", message); }
        public static void IsNull(object o, string message = null) { if (!IsNullLike(o)) Fail("expected null, got " + o, message); }
        public static void IsNotNull(object o, string message = null) { if (IsNullLike(o)) Fail("expected an object", message); }
        public static void Greater(double a, double b, string message = null) { if (!(a > b)) Fail(a + " is not greater than " + b, message); }
        public static void LessOrEqual(double a, double b, string message = null) { if (!(a <= b)) Fail(a + " is greater than " + b, message); }
        private static bool IsNumber(object o) { return o is int || o is long || o is float || o is double || o is uint; }
        private static bool IsNullLike(object o) { var u = o as UnityEngine.Object; return o == null || (!ReferenceEquals(u, null) && u == null); }
    }
}

namespace UnityEngine.TestTools
{
    [AttributeUsage(AttributeTargets.Method)] public sealed class UnityTestAttribute : Attribute { }
}
