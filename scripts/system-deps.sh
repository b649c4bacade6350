#!/usr/bin/env bash
# System tools some tests use (installed once; each is skipped when already present).
set -euo pipefail
need=()
# Unity client Core tests (unity_client/Tests/run.sh): the mono C# compiler (mcs) and runtime (mono).
command -v mcs >/dev/null 2>&1 || need+=(mono-mcs)
command -v mono >/dev/null 2>&1 || need+=(mono-runtime)
# Stream scale-out tests (tests/server/test_bus.py): a real NATS server on loopback.
command -v nats-server >/dev/null 2>&1 || need+=(nats-server)
command -v nginx >/dev/null 2>&1 || need+=(nginx-light)  # tests/server/test_proxy.py: the documented reverse proxy
# Dashboard / overlay browser test (tests/browser): headless Chromium and its WebDriver.
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v chromedriver >/dev/null 2>&1 || need+=(chromium-driver)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  else
    echo "courtside: please install: ${need[*]}" >&2
  fi
fi
# Stream Node.js client test (tests/node): protobufjs + ws from package.json into tests/node/node_modules.
node_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/node"
if command -v npm >/dev/null 2>&1 && [ -f "$node_dir/package.json" ] \
    && { [ ! -d "$node_dir/node_modules/protobufjs" ] || [ ! -d "$node_dir/node_modules/ws" ]; }; then
  (cd "$node_dir" && npm install --no-audit --no-fund --loglevel=error) \
    || echo "courtside: npm install in tests/node failed (the Node client test will be skipped)" >&2
fi
# 3D web viewer WebXR test (tests/browser/test_viewer3d_browser.py): the iwer emulated-headset runtime.
browser_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/browser"
if command -v npm >/dev/null 2>&1 && [ -f "$browser_dir/package.json" ] && [ ! -d "$browser_dir/node_modules/iwer" ]; then
  (cd "$browser_dir" && npm install --no-audit --no-fund --loglevel=error) \
    || echo "courtside: npm install in tests/browser failed (the WebXR viewer test will be skipped)" >&2
fi
