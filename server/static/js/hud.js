// The page's HTML overlay: status line with the freshness indicator, camera mode buttons, the stats card of
// the selected player, replay controls (only for a replay), XR buttons.
const $ = (id) => document.getElementById(id);
const clock = (us) => {
  const s = Math.max(0, us / 1e6), m = Math.floor(s / 60);
  return `${String(m).padStart(2, "0")}:${(s - 60 * m).toFixed(1).padStart(4, "0")}`;
};

/** The freshness text: live = age of the newest frame on the server clock; replay = the replay clock. */
export function freshnessText(fresh, hello) {
  if (!fresh) return "waiting for the clock ...";
  if (!fresh.replayClock) return `live · newest frame ${Math.round(fresh.ageMs)} ms old`;
  const start = (hello && hello.startTimeUs) || 0, end = (hello && hello.endTimeUs) || 0;
  // on screen: the playback time, or the newest frame when playback has run past it (paused, slowed, stalled)
  const pos = clock(Math.min(fresh.playbackUs, fresh.newestUs) - start), total = end > start ? ` / ${clock(end - start)}` : "";
  const what = hello && hello.isReplay ? "replay" : "recorded clock";
  const age = fresh.ageMs > 1000 ? `no new frame for ${(fresh.ageMs / 1000).toFixed(1)} s (paused?)`
    : `newest frame sent ${Math.round(fresh.ageMs)} ms ago`;
  return `${what} ${pos}${total} · ${age}`;
}

/** The game clock (schema v5, a Stats' `clock` decoded at capture time `atUs`) as shown at capture time `nowUs`:
 * "Q2 07:32", "H2 63:12", "Q4 00:00 final", "Q1 09:58 stopped"; "" without a clock. */
export function gameClockText(game, nowUs) {
  if (!game || !game.clock || !game.clock.period) return "";
  const c = game.clock, len = c.periodLengthS || 0;
  let e = (c.elapsedS || 0) + (c.running && nowUs > game.atUs ? (nowUs - game.atUs) / 1e6 : 0);
  if (len > 0) e = Math.min(e, len);
  const v = Math.max(0, c.countsDown ? len - e : (c.offsetS || 0) + e), t = Math.floor(v + 1e-6);
  const letter = c.sport === "football" ? "H" : c.sport === "basketball" ? "Q" : c.periods === 2 ? "H" : c.periods === 4 ? "Q" : "P";
  const label = c.periods && c.period > c.periods ? `OT${c.period - c.periods}` : `${letter}${c.period}`;
  const shown = `${String(Math.floor(t / 60)).padStart(2, "0")}:${String(t % 60).padStart(2, "0")}`;
  return `${label} ${shown}${c.ended ? " final" : c.running ? "" : " stopped"}`;
}

export function statsCard(id, prof, st, sample) {
  const name = prof ? `#${prof.number || "?"} ${prof.name || ""}` : `track ${id}`;
  const team = prof ? ({ 0: "home", 1: "away", 2: "official", 3: "team not known" }[prof.team || 0] || "") : "";
  const rows = st ? [["speed", `${(st.speedMps || 0).toFixed(1)} m/s`], ["top speed", `${(st.topSpeedMps || 0).toFixed(1)} m/s`],
    ["distance", `${(st.distanceM || 0).toFixed(0)} m`], ["sprints", `${st.sprintCount || 0}`],
    ["playing time", clock((st.playingTimeS || 0) * 1e6)], ["m / min", `${(st.metresPerMinute || 0).toFixed(0)}`]]
    : [["stats", "none yet (about 1 Hz)"]];
  if (sample) rows.push(["pose", sample.label || "estimated"]);
  if (sample && sample.identityId) rows.unshift(["player", `identity ${sample.identityId} (track ${id})`]);
  return `<b>${name}</b> <span class="team">${team}</span><table>` +
    rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("") + "</table>";
}

export class Hud {
  constructor({ onMode, onSeek, onXr, onFollow }) {
    this.status = $("status"); this.card = $("card"); this.replay = $("replay"); this.slider = $("seek");
    for (const b of document.querySelectorAll("[data-mode]")) b.onclick = () => onMode(b.dataset.mode);
    for (const b of document.querySelectorAll("[data-xr]")) b.onclick = () => onXr(b.dataset.xr);
    $("pause").onclick = () => { this.paused = !this.paused; $("pause").textContent = this.paused ? "play" : "pause"; onSeek(this.paused ? { pause: true } : { resume: true }); };
    $("back").onclick = () => onSeek({ relativeUs: -10e6 });
    $("fwd").onclick = () => onSeek({ relativeUs: 10e6 });
    $("speed").onchange = (e) => onSeek({ speed: parseFloat(e.target.value) });
    this.slider.onchange = () => onSeek({ timeUs: Math.round(this.start + (this.end - this.start) * this.slider.value / 1000) });
    $("player").onchange = (e) => onFollow(parseInt(e.target.value, 10));
    this.paused = false; this.start = 0; this.end = 0; this.players = "";
  }

  setHello(hello) {
    this.replay.hidden = !hello.isReplay;
    this.start = hello.startTimeUs || 0; this.end = hello.endTimeUs || 0;
    $("game").textContent = hello.gameId || "";
  }

  /** The quality menu (changing it reloads the page with ?quality=) and what the renderer is. */
  setQuality(quality, glName) {
    const sel = $("quality");
    sel.value = quality.name;
    sel.onchange = () => {
      const q = new URLSearchParams(location.search);
      q.set("quality", sel.value);
      location.search = q.toString();
    };
    const gl = $("gl");
    gl.textContent = quality.software ? `${/swiftshader/i.test(glName) ? "SwiftShader" : "software"} WebGL (CPU)` : "";
    gl.title = `WebGL renderer: ${glName || "not known"}${quality.software && !quality.chosen ? " (performance quality by default)" : ""}`;
  }

  setMode(mode) { for (const b of document.querySelectorAll("[data-mode]")) b.classList.toggle("on", b.dataset.mode === mode); }

  setXr(support) {
    $("vr").disabled = !support.vr; $("ar").disabled = !support.ar;
    $("vr").title = support.vr ? "immersive-vr" : "no immersive-vr in this browser";
    $("ar").title = support.ar ? "immersive-ar (hit-test)" : "no immersive-ar in this browser";
  }

  update(stream, fresh, sample, fps) {
    const n = sample.length, c = stream.counts;
    const err = stream.lastError ? ` · <span class="err">${stream.lastError}</span>` : "";
    const game = gameClockText(stream.game, fresh ? Math.min(fresh.playbackUs, fresh.newestUs) : 0);
    this.status.innerHTML = `${stream.connected ? "" : "connecting ... · "}${game ? `<b>${game}</b> · ` : ""}` +
      `${n} players · ${freshnessText(fresh, stream.hello)}` +
      ` · ${fps.toFixed(0)} fps${c.malformed ? ` · ${c.malformed} bad messages` : ""}${err}`;
    if (!this.replay.hidden && fresh && this.end > this.start && document.activeElement !== this.slider) {
      const on = Math.min(fresh.playbackUs, fresh.newestUs);
      this.slider.value = String(Math.round(1000 * (on - this.start) / (this.end - this.start)));
    }
    const ids = sample.map((p) => p.id).join(",");
    if (ids !== this.players) {  // the follow list
      this.players = ids;
      const sel = $("player"), keep = sel.value;
      sel.innerHTML = sample.map((p) => `<option value="${p.id}">#${p.number ?? p.id}</option>`).join("");
      if (ids.split(",").includes(keep)) sel.value = keep;
    }
  }

  showCard(html) { this.card.innerHTML = html; this.card.hidden = !html; }
}
