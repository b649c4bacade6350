#!/usr/bin/env bash
# Build Runtime/Core (pure C#, no UnityEngine) and its tests with mono, run them, print "N passed, N failed".
#
#   unity_client/Tests/run.sh                 # unit tests (exit 0 = all passed, 1 = a test failed, 2 = no build)
#   unity_client/Tests/run.sh live URL [N]    # also build the console client and play N frames from a live
#                                             # `courtside serve` at URL (ws://host:port/path), checking playback
#   unity_client/Tests/run.sh bench [SECONDS] # time decode / sample / retarget (JSON on stdout)
#   unity_client/Tests/run.sh typecheck       # compile Runtime/ + the sample against a stand-in of UnityEngine
#                                             # (Tests/UnityStandIn~: catches C# errors, not Unity API drift)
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
  "${csc[@]}" -target:exe -out:"$out/CoreBench.exe" -r:"$out/Courtside.Core.dll" -recurse:"$here/Bench/*.cs"
}
# rebuild only when a source is newer than the oldest output (or an output is missing)
up_to_date() {
  local o oldest=""
  for o in Courtside.Core.dll CoreTests.exe LiveClient.exe CoreBench.exe; do
    [ -f "$out/$o" ] || return 1
    if [ -z "$oldest" ] || [ "$out/$o" -ot "$oldest" ]; then oldest="$out/$o"; fi
  done
  [ -z "$(find "$pkg/Runtime/Core" "$here/Core" "$here/Live" "$here/Bench" -name '*.cs' -newer "$oldest" | head -1)" ]
}
if up_to_date; then
  :
elif ! build; then
  echo "unity tests: build failed" >&2
  echo "0 passed, 1 failed"
  exit 2
fi

case "$mode" in
  build) echo "$out" ;;
  typecheck)
    "${csc[@]}" -target:library -out:"$out/UnityEngine.StandIn.dll" "$here/UnityStandIn~/UnityEngine.cs" &&
    "${csc[@]}" -target:library -out:"$out/Courtside.Runtime.StandIn.dll" -r:"$out/Courtside.Core.dll" \
      -r:"$out/UnityEngine.StandIn.dll" -define:ENABLE_LEGACY_INPUT_MANAGER "$pkg"/Runtime/*.cs &&
    "${csc[@]}" -target:library -out:"$out/Courtside.Samples.StandIn.dll" -r:"$out/Courtside.Core.dll" \
      -r:"$out/UnityEngine.StandIn.dll" -r:"$out/Courtside.Runtime.StandIn.dll" "$pkg"/Samples~/Demo/*.cs &&
    echo "typecheck: Runtime/ and Samples~/ compile against the UnityEngine stand-in" ;;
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
  *) echo "usage: $0 [test [FILTER] | live URL [FRAMES] | bench [SECONDS] | typecheck | build]" >&2; exit 2 ;;
esac
