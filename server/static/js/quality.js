// The viewer's quality setting. "performance" (the default when WebGL runs on the CPU, e.g. SwiftShader):
// the scene drawn at half the page's resolution and scaled up, no antialiasing, players as shaded capsule
// impostors (two triangles per bone, one draw call). "quality" (the default on a GPU): the device's pixel
// ratio (at most 2), antialiasing, players as instanced cylinder and sphere meshes.
// URL: ?quality=performance|quality, ?scale=0.25..2 (render scale of the page's CSS pixels), ?aa=0|1.

export const QUALITIES = ["performance", "quality"];

const number = (v, lo, hi) => {
  const x = parseFloat(v);
  return Number.isFinite(x) && x >= lo && x <= hi ? x : null;
};

/** The settings for the URL parameters and the kind of GPU: {name, chosen, antialias, pixelRatio, impostors}. */
export function qualitySettings(params, software, devicePixelRatio = globalThis.devicePixelRatio || 1) {
  const asked = params.get("quality");
  const chosen = QUALITIES.includes(asked);
  const name = chosen ? asked : software ? "performance" : "quality";
  const perf = name === "performance";
  const scale = number(params.get("scale"), 0.25, 2) ?? (perf ? 0.5 : Math.min(devicePixelRatio, 2));
  const antialias = params.has("aa") ? params.get("aa") !== "0" : !perf;
  return { name, chosen, software, antialias, pixelRatio: scale, impostors: perf };
}
