// The C# reader against proto/courtside.proto itself: every field of every message has a C# field, and the golden
// files (made by make_golden.py from the Python encoder, every field filled) decode to a value in each of them.
using System;
using System.Collections;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using System.Reflection;
using System.Text.RegularExpressions;
using Courtside.Core.Wire;

namespace Courtside.Core.Tests
{
    public static class ProtoWalkTests
    {
        /// <summary>proto message name -> (field name, number) in the order of the .proto.</summary>
        public static Dictionary<string, List<KeyValuePair<string, int>>> ParseProto(string text)
        {
            var messages = new Dictionary<string, List<KeyValuePair<string, int>>>();
            var field = new Regex(@"^\s*(?:repeated\s+|optional\s+)?(?:map<[^>]+>|[\w.]+)\s+(\w+)\s*=\s*(\d+)");
            var open = new Regex(@"^\s*(message|enum|oneof)\s+(\w+)\s*\{");
            var stack = new Stack<string>();   // "message:Name", "enum:Name", "oneof:name"
            foreach (string raw in text.Split('\n'))
            {
                string line = raw;
                int c = line.IndexOf("//", StringComparison.Ordinal);
                if (c >= 0) line = line.Substring(0, c);
                Match m = open.Match(line);
                if (m.Success)
                {
                    stack.Push(m.Groups[1].Value + ":" + m.Groups[2].Value);
                    if (m.Groups[1].Value == "message") messages[m.Groups[2].Value] = new List<KeyValuePair<string, int>>();
                    continue;
                }
                if (line.Trim() == "}") { if (stack.Count > 0) stack.Pop(); continue; }
                string msg = stack.Where(s => s.StartsWith("message:", StringComparison.Ordinal)).Select(s => s.Substring(8)).FirstOrDefault();
                if (msg == null || stack.Peek().StartsWith("enum:", StringComparison.Ordinal)) continue;
                Match f = field.Match(line);
                if (f.Success && f.Groups[1].Value != "reserved")
                    messages[msg].Add(new KeyValuePair<string, int>(f.Groups[1].Value, int.Parse(f.Groups[2].Value)));
            }
            return messages;
        }

        /// <summary>The C# class of a proto message (PlayerState is WirePlayer: Core's PlayerState holds Unity metres).</summary>
        public static Type CSharpType(string message)
        {
            string name = message == "PlayerState" ? "WirePlayer" : message;
            return typeof(Envelope).Assembly.GetType("Courtside.Core.Wire." + name);
        }

        public static string Pascal(string snake)
        {
            return string.Concat(snake.Split('_').Select(p => p.Length == 0 ? "" : char.ToUpperInvariant(p[0]) + p.Substring(1)));
        }

        private static string ProtoPath()
        {
            string env = Environment.GetEnvironmentVariable("COURTSIDE_PROTO");
            if (!string.IsNullOrEmpty(env)) return env;
            return Path.GetFullPath(Path.Combine(TestRunner.GoldenDir, "..", "..", "..", "proto", "courtside.proto"));
        }

        private static Dictionary<string, List<KeyValuePair<string, int>>> Proto()
        {
            string path = ProtoPath();
            Assert.True(File.Exists(path), "proto/courtside.proto not found at " + path + " (set COURTSIDE_PROTO)");
            return ParseProto(File.ReadAllText(path));
        }

        [Test]
        public static void TheParserReadsTheProto()
        {
            var proto = Proto();
            Assert.True(proto.Count >= 20, "messages parsed: " + proto.Count);
            Assert.True(proto.Values.Sum(l => l.Count) >= 120, "fields parsed: " + proto.Values.Sum(l => l.Count));
            Assert.True(proto["PlayerState"].Contains(new KeyValuePair<string, int>("pose_state", 10)), "PlayerState.pose_state = 10");
            Assert.True(proto["Envelope"].Contains(new KeyValuePair<string, int>("seek", 22)), "oneof members are fields");
            Assert.True(proto["PlayerStatsMsg"].Contains(new KeyValuePair<string, int>("zone_time_s", 15)), "map fields");
            // a field the reader lacks is reported
            var extra = ParseProto("message Frame {\n  uint64 frame_id = 1;\n  repeated PlayerState players = 2;\n  bool replayed = 3;\n}\n");
            Assert.Equal(1, Missing(extra).Count, "a made-up Frame.replayed is missing from the C# Frame");
        }

        private static List<string> Missing(Dictionary<string, List<KeyValuePair<string, int>>> proto)
        {
            var missing = new List<string>();
            foreach (var kv in proto)
            {
                Type t = CSharpType(kv.Key);
                if (t == null) { missing.Add(kv.Key + " (no C# class)"); continue; }
                foreach (var f in kv.Value)
                    if (t.GetField(Pascal(f.Key), BindingFlags.Public | BindingFlags.Instance) == null)
                        missing.Add(kv.Key + "." + f.Key + " (" + t.Name + "." + Pascal(f.Key) + ")");
            }
            return missing;
        }

        [Test]
        public static void EveryProtoFieldHasACSharpField()
        {
            List<string> missing = Missing(Proto());
            Assert.True(missing.Count == 0, "the C# reader lacks: " + string.Join(", ", missing));
        }

        // (class name, field name) of every field holding a non-default value, walking a decoded object
        private static void Filled(object o, HashSet<string> into)
        {
            if (o == null) return;
            foreach (FieldInfo f in o.GetType().GetFields(BindingFlags.Public | BindingFlags.Instance))
            {
                object v = f.GetValue(o);
                if (v == null) continue;
                string key = o.GetType().Name + "." + f.Name;
                if (v is string) { if (((string)v).Length > 0) into.Add(key); }
                else if (v is byte[]) { if (((byte[])v).Length > 0) into.Add(key); }
                else if (v is IDictionary) { if (((IDictionary)v).Count > 0) into.Add(key); }
                else if (v is IList)
                {
                    var l = (IList)v;
                    if (l.Count > 0) into.Add(key);
                    foreach (object e in l) if (e != null && !(e is string) && !e.GetType().IsPrimitive) Filled(e, into);
                }
                else if (f.FieldType.IsClass && f.FieldType != typeof(string)) { into.Add(key); Filled(v, into); }
                else if (!v.Equals(Activator.CreateInstance(f.FieldType))) into.Add(key);
            }
        }

        [Test]
        public static void GoldenFilesFillAndTheReaderDecodesEveryField()
        {
            var filled = new HashSet<string>();
            foreach (string bin in Directory.GetFiles(TestRunner.GoldenDir, "*.bin"))
                Filled(Codec.DecodeEnvelope(File.ReadAllBytes(bin)), filled);
            var notDecoded = new List<string>();
            foreach (var kv in Proto())
            {
                Type t = CSharpType(kv.Key);
                if (t == null) continue;   // reported by EveryProtoFieldHasACSharpField
                foreach (var f in kv.Value)
                    if (!filled.Contains(t.Name + "." + Pascal(f.Key))) notDecoded.Add(kv.Key + "." + f.Key);
            }
            Assert.True(notDecoded.Count == 0, "no golden message decodes a value into: " + string.Join(", ", notDecoded)
                        + " (fill the field in make_golden.py, or decode it in Codec.cs)");
        }
    }
}
