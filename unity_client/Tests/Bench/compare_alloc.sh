#!/usr/bin/env bash
# Garbage of Core's decode and jitter-buffer sample: an older commit's Runtime/Core against this checkout's, in the
# same harness (AllocCompare.cs.txt: bytes per call after a warm-up, GC.GetAllocatedBytesForCurrentThread).
#   unity_client/Tests/Bench/compare_alloc.sh [COMMIT]      # default 5264b9f (before issue 22)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../../.." && pwd)"
commit="${1:-5264b9f}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
git -C "$repo" archive "$commit" unity_client/Runtime/Core | tar -x -C "$tmp"
mkdir -p "$tmp/old" "$tmp/new"
mcs -nologo -langversion:7.2 -target:library -out:"$tmp/old/Courtside.Core.dll" -recurse:"$tmp/unity_client/Runtime/Core/*.cs"
mcs -nologo -langversion:7.2 -target:library -out:"$tmp/new/Courtside.Core.dll" -recurse:"$repo/unity_client/Runtime/Core/*.cs"
for v in old new; do
  cp "$here/AllocCompare.cs.txt" "$tmp/$v/m.cs"
  mcs -nologo -out:"$tmp/$v/m.exe" -r:"$tmp/$v/Courtside.Core.dll" "$tmp/$v/m.cs"
  label="$commit"; [ "$v" = new ] && label="this checkout"
  echo "$label: $(cd "$tmp/$v" && mono m.exe "$repo/unity_client/Tests/golden/frame.bin")"
done
