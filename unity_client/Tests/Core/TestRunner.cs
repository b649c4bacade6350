// The Core test runner for mono (no NUnit needed): finds [Test] methods, runs each, prints
// "N passed, N failed" and exits 1 when any failed. Usage: mono CoreTests.exe [golden-dir] [name-filter]
using System;
using System.Collections.Generic;
using System.Linq;
using System.Reflection;

namespace Courtside.Core.Tests
{
    [AttributeUsage(AttributeTargets.Method)]
    public sealed class TestAttribute : Attribute { }

    public sealed class AssertionException : Exception
    {
        public AssertionException(string m) : base(m) { }
    }

    public static class Assert
    {
        public static void True(bool c, string what)
        {
            if (!c) throw new AssertionException(what);
        }

        public static void Equal<T>(T expected, T actual, string what)
        {
            if (!EqualityComparer<T>.Default.Equals(expected, actual))
                throw new AssertionException(what + ": expected " + expected + ", got " + actual);
        }

        public static void Near(double expected, double actual, double tol, string what)
        {
            if (double.IsNaN(actual) || Math.Abs(expected - actual) > tol)
                throw new AssertionException(what + ": expected " + expected + " ± " + tol + ", got " + actual);
        }

        public static void Near(Vec3 expected, Vec3 actual, float tol, string what)
        {
            float d = Vec3.Distance(expected, actual);
            if (float.IsNaN(d) || d > tol)
                throw new AssertionException(what + ": expected " + expected + ", got " + actual + " (off by " + d + ")");
        }

        public static T Throws<T>(Action a, string what) where T : Exception
        {
            try { a(); }
            catch (T e) { return e; }
            catch (Exception e) { throw new AssertionException(what + ": expected " + typeof(T).Name + ", got " + e.GetType().Name + ": " + e.Message); }
            throw new AssertionException(what + ": expected " + typeof(T).Name + ", nothing was thrown");
        }
    }

    public static class TestRunner
    {
        /// <summary>Folder of the golden wire files (first command-line argument).</summary>
        public static string GoldenDir = "golden";

        public static int Main(string[] args) { return Run(typeof(TestRunner).Assembly, args); }

        /// <summary>Run every public static [Test] method of <paramref name="assembly"/> (args: golden dir, filter).</summary>
        public static int Run(Assembly assembly, string[] args)
        {
            if (args.Length > 0) GoldenDir = args[0];
            string filter = args.Length > 1 && args[1].Length > 0 ? args[1] : null;
            var tests = assembly.GetTypes()
                .SelectMany(t => t.GetMethods(BindingFlags.Public | BindingFlags.Static))
                .Where(m => m.GetCustomAttributes(typeof(TestAttribute), false).Length > 0)
                .OrderBy(m => m.DeclaringType.Name + "." + m.Name).ToList();
            int passed = 0, failed = 0;
            foreach (var m in tests)
            {
                string name = m.DeclaringType.Name + "." + m.Name;
                if (filter != null && name.IndexOf(filter, StringComparison.OrdinalIgnoreCase) < 0) continue;
                try
                {
                    m.Invoke(null, null);
                    passed++;
                    Console.WriteLine("PASS " + name);
                }
                catch (TargetInvocationException e)
                {
                    failed++;
                    Exception inner = e.InnerException ?? e;
                    Console.WriteLine("FAIL " + name + ": " + inner.GetType().Name + ": " + inner.Message);
                    if (!(inner is AssertionException)) Console.WriteLine(inner.StackTrace);
                }
            }
            Console.WriteLine(passed + " passed, " + failed + " failed");
            return failed == 0 && passed > 0 ? 0 : 1;
        }
    }
}
