#!/usr/bin/env bash
# Build Runtime/Core (pure C#, no UnityEngine) and its tests with mono, run them, print "N passed, N failed".
#
#   unity_client/Tests/run.sh                 # unit tests (exit 0 = all passed, 1 = a test failed, 2 = no build)
#   unity_client/Tests/run.sh live URL [N]    # also build the console client and play N frames from a live
#                                             # `courtside serve` at URL (ws://host:port/path), checking playback
#   unity_client/Tests/run.sh bench [SECONDS] # time decode / sample / retarget (JSON on stdout)
#   unity_client/Tests/run.sh typecheck       # compile Runtime/, Samples~/ and Editor/ against stand-ins of UnityEngine,
#                                             # UnityEditor and the XR packages (Tests/UnityStandIn~), with and without
#                                             # the optional packages (catches C# errors; not a Unity compile)
#   unity_client/Tests/run.sh runtime [FILTER] # also run the MonoBehaviour tests through the stand-in (Tests/Runtime,
#                                             # Tests/Editor: the Unity Test Framework tests; Tests/StandIn~: mono only)
#   unity_client/Tests/run.sh build           # only build (prints the output folder)
#
# mono comes from Debian's packages (mono-mcs: the mcs compiler; mono-runtime: the VM). When they are missing
# and we are root, they are installed here (scripts/system-deps.sh does the same before CI's tests).
# Build outputs go to $COURTSIDE_UNITY_BUILD (default: a folder under ${TMPDIR:-/tmp}).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
pkg="$(dirname "$here")"
out="${COURTSIDE_UNITY_BUILD:-${TMPDIR:-/tmp}/courtside-unity-build-$(id -u)}"
mode="${1:-test}"

if ! command -v mcs >/dev/null 2>&1 || ! command -v mono >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "unity tests: installing mono (mono-mcs, mono-runtime) from Debian's packages" >&2
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      mono-mcs mono-runtime >/dev/null
  else
    echo "unity tests: mono is missing; install it with: sudo apt-get install mono-mcs mono-runtime" >&2
    exit 2
  fi
fi

mkdir -p "$out"
# C# 7.2 is the newest language mono's mcs accepts; Unity 2022.3 compiles the same sources as C# 9.
csc=(mcs -langversion:7.2 -nologo -warnaserror+ -debug- -optimize+)
build() {
  # Core alone first: proves it needs nothing but the base class library (no UnityEngine, no test code).
  "${csc[@]}" -target:library -out:"$out/Courtside.Core.dll" -r:System.dll -recurse:"$pkg/Runtime/Core/*.cs" &&
  "${csc[@]}" -target:exe -out:"$out/CoreTests.exe" -r:"$out/Courtside.Core.dll" -recurse:"$here/Core/*.cs" &&
  "${csc[@]}" -target:exe -out:"$out/LiveClient.exe" -r:"$out/Courtside.Core.dll" -r:System.dll \
    -recurse:"$here/Live/*.cs" &&
  "${csc[@]}" -target:exe -out:"$out/HangWatch.exe" -r:"$out/Courtside.Core.dll" -recurse:"$here/Hang/*.cs" &&
  "${csc[@]}" -target:exe -out:"$out/CoreBench.exe" -r:"$out/Courtside.Core.dll" -r:"$out/CoreTests.exe" -recurse:"$here/Bench/*.cs"
}
# rebuild only when a source is newer than the oldest output (or an output is missing)
up_to_date() {
  local o oldest=""
  for o in Courtside.Core.dll CoreTests.exe LiveClient.exe HangWatch.exe CoreBench.exe; do
    [ -f "$out/$o" ] || return 1
    if [ -z "$oldest" ] || [ "$out/$o" -ot "$oldest" ]; then oldest="$out/$o"; fi
  done
  [ -z "$(find "$pkg/Runtime/Core" "$here/Core" "$here/Live" "$here/Hang" "$here/Bench" -name '*.cs' -newer "$oldest" | head -1)" ]
}
if up_to_date; then
  :
elif ! build; then
  echo "unity tests: build failed" >&2
  echo "0 passed, 1 failed"
  exit 2
fi

# Runtime/, Samples~/ and Editor/ against the stand-ins of UnityEngine, UnityEditor and the XR packages
# (Tests/UnityStandIn~): "plain" = no optional package (legacy input), "full" = every COURTSIDE_* package define.
# plain/ also gets the Unity Test Framework tests (Tests/Runtime, Tests/Editor, against an NUnit stand-in) and the
# mono-only MonoBehaviour tests (Tests/StandIn~), run by `run.sh runtime`.
standin() {
  local si="$here/UnityStandIn~" full="COURTSIDE_INPUT_SYSTEM;COURTSIDE_CORE_UTILS;COURTSIDE_ARFOUNDATION;COURTSIDE_TMP;COURTSIDE_OPENXR"
  mkdir -p "$out/plain" "$out/full" "$out/full-editor"
  "${csc[@]}" -target:library -out:"$out/UnityEngine.dll" -r:"$out/Courtside.Core.dll" "$si/UnityEngine.cs" \
    "$si/UnityEngine.Values.cs" &&
  "${csc[@]}" -target:library -out:"$out/UnityEditor.dll" -r:"$out/UnityEngine.dll" "$si/UnityEditor.cs" &&
  "${csc[@]}" -target:library -out:"$out/full/UnityPackages.dll" -r:"$out/UnityEngine.dll" "$si/Packages.cs" &&
  "${csc[@]}" -target:library -out:"$out/full-editor/UnityPackages.dll" -r:"$out/UnityEngine.dll" -r:"$out/UnityEditor.dll" \
    -define:UNITY_EDITOR_STANDIN "$si/Packages.cs" &&
  "${csc[@]}" -target:library -out:"$out/NUnit.StandIn.dll" -r:"$out/UnityEngine.dll" "$si/NUnit.cs" &&
  local v core="-r:$out/Courtside.Core.dll" eng="-r:$out/UnityEngine.dll"
  for v in plain full; do
    local defs="ENABLE_LEGACY_INPUT_MANAGER" pk="" pke=""
    if [ "$v" = full ]; then defs="$full"; pk="-r:$out/full/UnityPackages.dll"; pke="-r:$out/full-editor/UnityPackages.dll"; fi
    "${csc[@]}" -target:library -out:"$out/$v/Courtside.Runtime.dll" $core $eng $pk -define:"$defs" "$pkg"/Runtime/*.cs &&
    "${csc[@]}" -target:library -out:"$out/$v/Courtside.Samples.Demo.dll" $core $eng $pk -r:"$out/$v/Courtside.Runtime.dll" \
      "$pkg"/Samples~/Demo/*.cs &&
    "${csc[@]}" -target:library -out:"$out/$v/Courtside.Editor.dll" $core $eng ${pke:-} -r:"$out/UnityEditor.dll" \
      -r:"$out/$v/Courtside.Runtime.dll" -define:"$defs;UNITY_EDITOR" "$pkg"/Editor/*.cs || return 1
  done
  "${csc[@]}" -target:library -out:"$out/plain/Courtside.Runtime.Tests.dll" $core $eng -r:"$out/NUnit.StandIn.dll" \
    -r:"$out/plain/Courtside.Runtime.dll" -r:"$out/plain/Courtside.Samples.Demo.dll" "$here"/Runtime/*.cs &&
  "${csc[@]}" -target:library -out:"$out/plain/Courtside.Editor.Tests.dll" $core $eng -r:"$out/NUnit.StandIn.dll" \
    -r:"$out/UnityEditor.dll" -r:"$out/plain/Courtside.Runtime.dll" -r:"$out/plain/Courtside.Editor.dll" "$here"/Editor/*.cs &&
  "${csc[@]}" -target:exe -out:"$out/plain/StandInTests.exe" $core $eng -r:"$out/NUnit.StandIn.dll" -r:"$out/CoreTests.exe" \
    -r:"$out/plain/Courtside.Runtime.dll" -r:"$out/plain/Courtside.Samples.Demo.dll" \
    -r:"$out/plain/Courtside.Runtime.Tests.dll" -r:"$out/plain/Courtside.Editor.Tests.dll" "$here"/StandIn~/*.cs &&
  "${csc[@]}" -target:exe -out:"$out/full/StandInFullTests.exe" $core $eng -r:"$out/full/UnityPackages.dll" \
    -r:"$out/CoreTests.exe" -r:"$out/full/Courtside.Runtime.dll" "$here"/StandIn~/Full/*.cs &&
  cp "$out"/UnityEngine.dll "$out"/Courtside.Core.dll "$out"/CoreTests.exe "$out/full/" &&
  cp "$out"/UnityEngine.dll "$out"/UnityEditor.dll "$out"/NUnit.StandIn.dll "$out"/Courtside.Core.dll "$out"/CoreTests.exe "$out/plain/"
}

case "$mode" in
  build) echo "$out" ;;
  typecheck)
    standin && echo "typecheck: Runtime/, Samples~/ and Editor/ compile against the stand-ins, without and with the XR packages" ;;
  runtime)
    standin || { echo "unity tests: stand-in build failed" >&2; echo "0 passed, 1 failed"; exit 2; }
    cd "$out"
    passed=0; failed=0
    for exe in plain/StandInTests.exe full/StandInFullTests.exe; do
      log="$(mono --debug "$out/$exe" "$here/golden" "${2:-}" 2>&1 || true)"
      printf '%s\n' "$log" | grep -v -E '^[0-9]+ passed, [0-9]+ failed$' || true
      sum="$(printf '%s\n' "$log" | grep -E '^[0-9]+ passed, [0-9]+ failed$' | tail -1)"
      if [ -z "$sum" ]; then failed=$((failed + 1)); continue; fi
      passed=$((passed + ${sum%% *}))
      failed=$((failed + $(printf '%s' "$sum" | sed -E 's/.* ([0-9]+) failed$/\1/')))
    done
    echo "$passed passed, $failed failed"
    [ "$failed" = 0 ] && [ "$passed" -gt 0 ] ;;
  test)
    cd "$out"
    COURTSIDE_PROTO="${COURTSIDE_PROTO:-$(dirname "$pkg")/proto/courtside.proto}" \
      exec mono --debug "$out/CoreTests.exe" "$here/golden" "${2:-}" ;;
  bench)
    cd "$out"
    exec mono "$out/CoreBench.exe" "$here/golden" "${2:-1}" ;;
  live)
    shift
    cd "$out"
    exec mono --debug "$out/LiveClient.exe" "$@" ;;
  *) echo "usage: $0 [test [FILTER] | runtime [FILTER] | live URL [FRAMES] | bench [SECONDS] | typecheck | build]" >&2; exit 2 ;;
esac
