/* eeec live view: one page for the live daemon (WebSocket) and for replays (eeec view).
   Plain JS, no build step, no external assets. Read-only: the page sends nothing
   that commands anything. Both modes build the same "frame" and call render(frame). */
"use strict";

const WINDOW_S = 30;
const LEVELS = ["Very Low", "Low", "Medium", "High", "Very High"];
const RULES = {1: "rule i (gentle)", 2: "rule ii (cautious)", 3: "rule iii (brake)"};
const FIS_IN = [["imp_goal", "ImpGoal"], ["ach_goal", "AchGoal"], ["distance_in", "distance"],
                ["speed_in", "speed"], ["sor", "sense of reality"], ["proximity", "proximity"]];
const FIS_OUT = [["undesirability", "undesirability"], ["likelihood", "likelihood"], ["ig", "IG (Ig)"]];
const WARN = new Set(["disconnect", "open_failed", "failsafe", "stop", "encoder_fault", "board_reset",
                      "identity_mismatch", "front_fault", "permanence", "config_locked"]);
const ROLES = ["thalamus", "motor"];

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const TOKEN = params.get("token");
const withToken = (path) => TOKEN ? path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(TOKEN) : path;

function fmt(v, digits = 2, unit = "") {
  if (v === null || v === undefined || (typeof v === "number" && !isFinite(v))) return "–";
  if (typeof v !== "number") return String(v);
  return v.toFixed(digits) + (unit ? " " + unit : "");
}
function setText(id, text) { const el = $(id); if (el && el.textContent !== text) el.textContent = text; }

// ------------------------------------------------------------------ panels
function buildFisRows() {
  for (const [tbody, items, cls] of [["fis-inputs", FIS_IN, "mini"], ["fis-outputs", FIS_OUT, "mini out"]]) {
    const tb = $(tbody);
    for (const [key, label] of items) {
      const tr = document.createElement("tr");
      tr.innerHTML = `<th>${label}</th><td class="b"><div class="${cls}"><div id="bar-${key}"></div></div></td>` +
                     `<td class="v mono" id="fis-${key}">–</td>`;
      tb.appendChild(tr);
    }
  }
}

function render(f) {
  const row = f.row || {};
  setText("clock", "t = " + fmt(f.t, 2, "s"));
  // fear
  const tile = $("fear-tile");
  const hasFear = row.fear_intensity !== undefined && row.fear_intensity !== null;
  const level = (row.level === null || row.level === undefined) ? null : Math.max(0, Math.min(4, Math.round(row.level)));
  tile.dataset.level = level === null ? "" : String(level);
  setText("fear-level", level === null ? (f.row && !hasFear ? "no fear model" : "–") : (row.level_name || LEVELS[level]));
  setText("fear-intensity", fmt(row.fear_intensity, 3));
  setText("fear-potential", fmt(row.fear_potential, 3));
  setText("fear-sent", fmt(row.fear_level_sent, 0));
  $("fear-bar").style.width = hasFear ? Math.max(0, Math.min(1, row.fear_intensity)) * 100 + "%" : "0";
  for (const [key] of FIS_IN.concat(FIS_OUT)) {
    const v = row[key];
    setText("fis-" + key, fmt(v, 3));
    $("bar-" + key).style.width = (typeof v === "number" && isFinite(v) ? Math.max(0, Math.min(1, v)) * 100 : 0) + "%";
  }
  // rule and learning
  setText("rule", row.rule ? (RULES[Math.round(row.rule)] || "rule " + row.rule) : "–");
  setText("learned", row.learned_mode === undefined || row.learned_mode === null ? "–" :
          (row.learned_mode ? "aggressive leader (rule iv)" : "normal"));
  setText("switches", fmt(row.switches_in_window, 0));
  setText("target-accel", fmt(row.target_accel_mps2, 2, "m/s²"));
  setText("target-speed", fmt(row.target_speed_mps, 2, "m/s"));
  // a gap-law controller (eeec-plus, the baselines): which term governs, its desired and guard gaps
  const gov = row.ctrl_state;
  setText("gap-law", gov ? gov + (row.time_headway_s !== undefined && row.time_headway_s !== null ?
          ` (T ${fmt(row.time_headway_s, 2, "s")}, b ${fmt(row.comfort_decel_mps2, 2, "m/s²")})` : "") : "–");
  setText("gap-law-gaps", row.desired_gap_m === undefined && row.guard_gap_m === undefined ? "–" :
          `${fmt(row.desired_gap_m, 2, "m")} / ${fmt(row.guard_gap_m, 2, "m")}`);
  // failsafe
  const fs = f.failsafe;
  const fsEl = $("failsafe");
  fsEl.dataset.ok = fs === "armed" ? "yes" : (fs ? "no" : "");
  setText("failsafe", fs === "armed" ? "armed (driving allowed)" : fs ? "FAILSAFE: " + fs : "unknown");
  setText("daemon-state", f.state || "–");
  setText("mode-sent", f.mode || row.mode || "–");
  setText("actuation", `${fmt(row.throttle_permille, 0)} ‰ / ${fmt(row.brake_permille, 0)} ‰`);
  setText("encoder", f.encoder_fault ? "FAULT (stopped until reset)" : "ok");
  setText("envelope", envelopeText(row));
  setText("guard", guardText(row));
  // links
  for (const role of ROLES) {
    const l = (f.links || {})[role] || {};
    const st = $("link-" + role + "-state");
    st.dataset.state = l.state || "";
    setText("link-" + role + "-state", l.state || "–");
    setText("link-" + role + "-fps", fmt(l.fps, 1));
    setText("link-" + role + "-ok", fmt(l.ok, 0));
    setText("link-" + role + "-crc", fmt(l.crc_errors, 0));
    setText("link-" + role + "-gaps", fmt(l.seq_gaps, 0));
    setText("link-" + role + "-reconnects", fmt(l.reconnects, 0));
  }
  const lr = f.last_reconnect;
  setText("last-reconnect", lr ? `${fmt(lr.t, 2, "s")}: ${lr.detail}` : "none");
  // events (newest first)
  renderEvents(f.events || []);
  // truth
  if (f.truthNow !== undefined) {
    const tn = f.truthNow;
    if ($("truth-panel").hidden) {
      $("truth-panel").hidden = false;
      for (const el of document.querySelectorAll(".truthkey")) el.hidden = false;
    }
    setText("truth-gap", tn ? fmt(tn.gap_m, 2, "m") : "–");
    setText("truth-speed", tn ? fmt(tn.ego_speed_mps, 2, "m/s") : "–");
    setText("truth-lead", tn ? fmt(tn.lead_speed_mps, 2, "m/s") : "–");
    setText("truth-ttc", tn ? fmt(tn.ttc_s, 2, "s") : "–");
    setText("truth-collided", tn ? (tn.collided ? "COLLISION" : "no") : "–");
  }
  drawTrace(f);
  drawSituation(f, runMeta);
}

let lastEventsKey = "";
function renderEvents(events) {
  const key = events.length + ":" + (events.length ? events[events.length - 1].t + events[events.length - 1].name : "");
  if (key === lastEventsKey) return;
  lastEventsKey = key;
  const ol = $("events");
  ol.textContent = "";
  for (const e of events.slice(-30).reverse()) {
    const li = document.createElement("li");
    if (WARN.has(e.name)) li.className = "warn";
    const t = document.createElement("span"); t.className = "mono"; t.textContent = fmt(e.t, 2, "s");
    const n = document.createElement("span"); n.className = "ev-name"; n.textContent = e.name;
    const d = document.createElement("span"); d.textContent = e.detail || "";
    li.append(t, n, d);
    ol.appendChild(li);
  }
}

// ------------------------------------------------------------------ trace canvas
function drawTrace(f) {
  const cv = $("trace");
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(300, Math.round(cv.clientWidth * dpr)), h = Math.round(w * 0.29);
  if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; }
  const g = cv.getContext("2d");
  g.clearRect(0, 0, w, h);
  const tNow = f.t ?? 0, t0 = tNow - WINDOW_S;
  const pad = {l: 44 * dpr, r: 44 * dpr, t: 8 * dpr, b: 20 * dpr};
  const pts = f.trace || [], truth = f.truthTrace || [];
  let gmax = 5, vmax = 3;
  for (const p of pts) { if (p[1] > gmax) gmax = p[1]; if (p[2] > vmax) vmax = p[2]; }
  for (const p of truth) { if (p[1] > gmax) gmax = p[1]; if (p[2] > vmax) vmax = p[2]; }
  gmax = Math.ceil(Math.min(gmax, 50)); vmax = Math.ceil(Math.min(vmax, 30));
  const X = (t) => pad.l + (t - t0) / WINDOW_S * (w - pad.l - pad.r);
  const Yg = (v) => h - pad.b - v / gmax * (h - pad.t - pad.b);
  const Yv = (v) => h - pad.b - v / vmax * (h - pad.t - pad.b);
  g.font = `${11 * dpr}px sans-serif`;
  g.strokeStyle = "#2c3540"; g.fillStyle = "#8d99a6"; g.lineWidth = 1;
  for (let i = 0; i <= 5; i++) {
    const y = pad.t + i / 5 * (h - pad.t - pad.b);
    g.beginPath(); g.moveTo(pad.l, y); g.lineTo(w - pad.r, y); g.stroke();
    g.textAlign = "right"; g.fillText((gmax * (1 - i / 5)).toFixed(1) + " m", pad.l - 4 * dpr, y + 4 * dpr);
    g.textAlign = "left"; g.fillText((vmax * (1 - i / 5)).toFixed(1), w - pad.r + 4 * dpr, y + 4 * dpr);
  }
  g.textAlign = "center";
  for (let s = 0; s <= WINDOW_S; s += 5) g.fillText(s === WINDOW_S ? "now" : `-${WINDOW_S - s} s`, X(t0 + s), h - 5 * dpr);
  const line = (arr, idx, Y, colour, width) => {
    g.strokeStyle = colour; g.lineWidth = width * dpr; g.beginPath();
    let open = false;
    for (const p of arr) {
      if (p[0] < t0 || p[0] > tNow + 0.5) continue;
      const v = p[idx];
      if (v === null || v === undefined) { open = false; continue; }
      const x = X(p[0]), y = Y(Math.min(v, idx === 1 ? gmax : vmax));
      if (open) g.lineTo(x, y); else g.moveTo(x, y);
      open = true;
    }
    g.stroke();
  };
  line(truth, 1, Yg, "#c58cff", 1.5);
  line(truth, 2, Yv, "#ff9fd0", 1.5);
  line(pts, 1, Yg, "#4fb3ff", 2);
  line(pts, 2, Yv, "#f6d04d", 2);
  const last = pts.length ? pts[pts.length - 1] : null;
  setText("trace-now", last ? `gap ${fmt(last[1], 2, "m")}  speed ${fmt(last[2], 2, "m/s")}` : "");
}

// ------------------------------------------------------------------ live mode
const live = {trace: [], ws: null, retry: 500, lastMsg: 0, snap: null, dirty: false};

function connectLive() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  const ws = new WebSocket(withToken(`${proto}//${location.host}/ws`));
  live.ws = ws;
  let first = true;
  ws.onopen = () => { live.retry = 500; setConn("live"); };
  ws.onmessage = (ev) => {
    let msg;
    try { msg = JSON.parse(ev.data); } catch (e) { return; }
    live.lastMsg = performance.now();
    if (first) { live.trace = []; first = false; }      // a (re)connect brings the last 30 s again
    for (const p of msg.trace || []) {
      if (live.trace.length && p[0] < live.trace[live.trace.length - 1][0] - 1) live.trace = [];  // daemon restarted
      live.trace.push(p);
    }
    live.snap = msg.snap;
    live.dirty = true;
    setConn("live");
  };
  ws.onclose = () => {
    live.ws = null;
    setConn("disconnected");
    setTimeout(connectLive, live.retry);
    live.retry = Math.min(5000, live.retry * 2);
  };
  ws.onerror = () => { try { ws.close(); } catch (e) { /* closed already */ } };
}

function setConn(state) {
  const el = $("conn-status");
  el.dataset.state = state;
  setText("conn-status", state === "live" ? "live" : state === "stale" ? "no data" : state);
}

// the motor board's safety envelope: which rule clips the host's request (old logs: no column)
function envelopeText(row) {
  const rule = row.envelope_rule;
  if (rule === undefined || rule === null) return "–";
  const gap = row.envelope_gap_mm;
  const gapText = typeof gap === "number" && isFinite(gap) ? `, gap ${fmt(gap / 1000, 2, "m")}` : ", gap unknown";
  return (rule === "none" ? "passes" : "CLIPS: " + rule.replace(/_/g, " ")) + gapText;
}

// the daemon's own guards: creep (nothing heard / unknown speed), permanence (a vanished object)
function guardText(row) {
  if (row.guard === undefined) return "–";
  const parts = [];
  if (row.guard === "permanence") parts.push(`BRAKE: vanished object at ${fmt(row.permanence_gap_m, 2, "m")}`);
  else if (row.permanence_gap_m !== null && row.permanence_gap_m !== undefined)
    parts.push(`vanished object dead-reckoned at ${fmt(row.permanence_gap_m, 2, "m")}`);
  if (row.creep) parts.push("creep: " + row.creep);
  if (row.speed_unknown) parts.push("speed unknown");
  return parts.length ? parts.join("; ") : "none";
}

function liveFrame() {
  const s = live.snap;
  if (!s) return null;
  const st = s.status || {};
  const links = {};
  for (const role of ROLES) {
    const l = (st.links || {})[role] || {};
    links[role] = {...l, fps: (s.rates || {})[role]};
  }
  const t = st.t ?? (s.row ? s.row.host_time_s : 0);
  while (live.trace.length && live.trace[0][0] < t - WINDOW_S - 1) live.trace.shift();
  return {t, row: s.row, state: st.state, failsafe: st.failsafe, mode: st.mode, encoder_fault: st.encoder_fault,
          links, last_reconnect: s.last_reconnect, events: s.events, trace: live.trace};
}

function liveLoop() {
  if (live.ws && live.lastMsg && performance.now() - live.lastMsg > 2000) setConn("stale");
  if (live.dirty) {          // redraw only when something new came in
    live.dirty = false;
    const f = liveFrame();
    if (f) render(f);
  }
  requestAnimationFrame(liveLoop);
}

// ------------------------------------------------------------------ replay mode
const rep = {data: null, t: 0, t0: 0, t1: 1, playing: false, times: [], truthTimes: []};

function bisect(arr, x) {         // index of the last element <= x, or -1
  let lo = 0, hi = arr.length;
  while (lo < hi) { const mid = (lo + hi) >> 1; if (arr[mid] <= x) lo = mid + 1; else hi = mid; }
  return lo - 1;
}

function showProblems(list) {
  const box = $("problems");
  if (!list || !list.length) { box.hidden = true; return; }
  box.hidden = false;
  box.innerHTML = "<strong>What is wrong with this file</strong> (the rest is shown):<ul></ul>";
  for (const p of list) { const li = document.createElement("li"); li.textContent = p; box.querySelector("ul").appendChild(li); }
}

function replayFrame(t) {
  const d = rep.data, ticks = d.ticks, times = rep.times;
  const i = bisect(times, t);
  const row = {};
  if (i >= 0) for (const c of d.columns) row[c] = ticks[c][i];
  // links from the events up to t
  const links = {thalamus: {state: "down", reconnects: 0}, motor: {state: "down", reconnects: 0}};
  let lastRec = null, motorFailsafe = null;
  const evs = [];
  for (const e of d.events) {
    if (e.t > t) break;
    evs.push(e);
    const role = (e.detail || "").split(/[ :]/)[0];
    const l = links[role];
    if (!l) continue;
    if (e.name === "connect" || e.name === "reconnect") l.state = "identifying";
    if (e.name === "identified") l.state = "up";
    if (e.name === "disconnect" || e.name === "open_failed") l.state = "down";
    if (e.name === "reconnect") { l.reconnects += 1; lastRec = e; }
  }
  if (i >= 0) {
    // frames per second over the last second, from the link counters
    const j = Math.max(0, bisect(times, t - 1));
    const dt = times[i] - times[j];
    for (const role of ROLES) {
      const l = links[role];
      l.ok = row[role + "_ok"]; l.crc_errors = row[role + "_crc_errors"]; l.seq_gaps = row[role + "_seq_gaps"];
      const okj = ticks[role + "_ok"] ? ticks[role + "_ok"][j] : null;
      l.fps = dt > 0.3 && l.ok !== null && okj !== null ? (l.ok - okj) / dt : null;
    }
    motorFailsafe = row.motor_failsafe;
  }
  const lo = bisect(times, t - WINDOW_S);
  const trace = [];
  for (let k = Math.max(0, lo); k <= i; k++) trace.push([times[k], ticks.front_m ? ticks.front_m[k] : null,
                                                          ticks.ego_speed_mps ? ticks.ego_speed_mps[k] : null]);
  const f = {t, row: i >= 0 ? row : null, state: row.daemon_state, failsafe: motorFailsafe, mode: row.mode,
             links, last_reconnect: lastRec ? {t: lastRec.t, detail: lastRec.detail} : null, events: evs, trace};
  const tr = d.truth;
  if (tr) {
    const tt = rep.truthTimes;        // truth times on the log's clock
    const k = bisect(tt, t);
    f.truthNow = k >= 0 ? {gap_m: tr.gap_m[k], ego_speed_mps: tr.ego_speed_mps[k],
                           lead_speed_mps: tr.lead_speed_mps ? tr.lead_speed_mps[k] : null,
                           ttc_s: tr.ttc_s ? tr.ttc_s[k] : null, collided: tr.collided ? tr.collided[k] : 0} : null;
    const k0 = Math.max(0, bisect(tt, t - WINDOW_S));
    f.truthTrace = [];
    for (let m = k0; m <= k; m++) f.truthTrace.push([tt[m], tr.gap_m[m], tr.ego_speed_mps[m]]);
  }
  return f;
}

function setReplayTime(t) {
  rep.t = Math.max(rep.t0, Math.min(rep.t1, t));
  const s = $("slider");
  s.value = String(Math.round((rep.t - rep.t0) / Math.max(1e-9, rep.t1 - rep.t0) * 1000));
  setText("slider-time", `${fmt(rep.t, 2)} / ${fmt(rep.t1, 2)} s`);
  render(replayFrame(rep.t));
}

async function startReplay() {
  setConn("replay");
  setText("conn-status", "loading");
  let d;
  try {
    const r = await fetch(withToken("api/replay"), {cache: "no-store"});
    if (!r.ok) throw new Error("HTTP " + r.status);
    d = await r.json();
  } catch (e) {
    setConn("error");
    showProblems(["could not load the replay: " + e]);
    return;
  }
  rep.data = d;
  runMeta = d.meta || {};
  rep.times = d.ticks.host_time_s || [];
  if (d.truth) { const off = d.truth.offset_s || 0; rep.truthTimes = d.truth.t_s.map((x) => x - off); }
  const evTimes = d.events.map((e) => e.t);
  const firsts = [], lasts = [];
  if (rep.times.length) { firsts.push(rep.times[0]); lasts.push(rep.times[rep.times.length - 1]); }
  if (evTimes.length) { firsts.push(evTimes[0]); lasts.push(evTimes[evTimes.length - 1]); }
  rep.t0 = firsts.length ? Math.min(...firsts) : 0;
  rep.t1 = lasts.length ? Math.max(...lasts) : 1;
  if (rep.t1 <= rep.t0) rep.t1 = rep.t0 + 1;
  setText("mode-label", "replay: " + d.file);
  setText("controller", d.meta && d.meta.controller ? "controller " + d.meta.controller : "");
  setConn("replay");
  showProblems(d.problems);
  $("replay-bar").hidden = false;
  const s = $("slider");
  s.addEventListener("input", () => { rep.playing = false; setPlay(); setReplayTime(rep.t0 + s.value / 1000 * (rep.t1 - rep.t0)); });
  $("play").addEventListener("click", () => { rep.playing = !rep.playing; if (rep.playing && rep.t >= rep.t1) rep.t = rep.t0; setPlay(); lastTs = null; });
  document.addEventListener("keydown", (e) => {
    if (e.key === "ArrowRight") setReplayTime(rep.t + (e.shiftKey ? 5 : 0.5));
    if (e.key === "ArrowLeft") setReplayTime(rep.t - (e.shiftKey ? 5 : 0.5));
    if (e.key === " ") { e.preventDefault(); $("play").click(); }
  });
  setReplayTime(rep.t1);
  document.body.dataset.ready = "replay";
  requestAnimationFrame(playLoop);
}

let lastTs = null;
function setPlay() { $("play").textContent = rep.playing ? "❚❚" : "▶"; }
function playLoop(ts) {
  if (rep.playing) {
    if (lastTs !== null) setReplayTime(rep.t + (ts - lastTs) / 1000);
    if (rep.t >= rep.t1) { rep.playing = false; setPlay(); }
  }
  lastTs = ts;
  requestAnimationFrame(playLoop);
}

// ------------------------------------------------------------------ start
let runMeta = {};        // the run's metadata (the run log's header, or the daemon's): situation.js
async function main() {
  buildFisRows();
  let info = {mode: "live"};
  try {
    const r = await fetch(withToken("api/info"), {cache: "no-store"});
    if (r.ok) info = await r.json();
  } catch (e) { /* the server is not there yet: live mode retries */ }
  if (info.mode === "replay") return startReplay();
  setText("mode-label", "live view");
  const m = info.meta || {};
  runMeta = m;
  setText("controller", m.controller ? `controller ${m.controller}` : "");
  document.body.dataset.ready = "live";
  connectLive();
  requestAnimationFrame(liveLoop);
}
main();
