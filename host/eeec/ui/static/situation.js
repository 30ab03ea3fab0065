// eeec live view: the situation picture, a top-down drawing of what the vehicle knows now.
//
// The ego at the left, pointing right; the three sonar cones (front, left, right) each drawn out
// to its current reading and coloured by what the reading says (an echo, nothing heard, too
// close, stale); the tracked object at the front gap; the stopping distance of the appraisal
// (eq. 2, SSD = v t_r + v^2 / 2a, from the run's metadata) and the required gap (SSD + margin);
// the motor board's safety envelope gap and rule (envelope_gap_mm, envelope_rule); an object the
// daemon keeps after it vanished (permanence_gap_m); the bench's true gap when there is
// truth. The lane is tinted by the fear level. Everything is drawn from one frame `f`, so the
// replay's slider moves it.
"use strict";

const SIT = {
  rangeM: 6.0,                       // metres shown ahead of the bumper
  egoLenM: 0.5, egoWidM: 0.3,        // the prototype (sim_bench's default_mounts)
  halfBeamDeg: 15,                   // HC-SR04: about a 30 degree cone
  mounts: [                          // [name, heading deg (0 front, 90 left), column prefix]
    ["front", 0, "front"], ["left", 90, "left"], ["right", -90, "right"],
  ],
  levelColors: ["#2e9d4f", "#9cc23a", "#e8c22c", "#ee7b22", "#e0332f"],
};

function sitNum(v) { return typeof v === "number" && isFinite(v) ? v : null; }

// What a sonar reading says, for its colour and label.
function sonarKind(status, dist) {
  if (status === "ok" && dist !== null) return "echo";
  if (status === "too_close") return "close";
  if (status === "out_of_range") return "beyond";
  if (status === "no_target") return "nothing";
  if (!status) return "none";
  return "fault";                    // no_echo, timeout: the sensor did not answer
}
const SONAR_STYLE = {
  echo: ["rgba(79,179,255,0.30)", "#4fb3ff", "echo"],
  close: ["rgba(224,51,47,0.45)", "#e0332f", "too close"],
  beyond: ["rgba(79,179,255,0.10)", "#6f8aa3", "nothing in range"],
  nothing: ["rgba(141,153,166,0.12)", "#8d99a6", "nothing heard"],
  fault: ["rgba(238,123,34,0.25)", "#ee7b22", "no answer"],
  none: ["rgba(141,153,166,0.06)", "#5b6570", "no reading"],
};

function stoppingDistances(meta, v) {
  const tr = sitNum(parseFloat(meta.ssd_reaction_s)), a = sitNum(parseFloat(meta.ssd_decel_mps2));
  const margin = sitNum(parseFloat(meta.ssd_margin_m));
  if (tr === null || a === null || a <= 0 || v === null) return null;
  const ssd = Math.max(0, v) * tr + Math.max(0, v) ** 2 / (2 * a);
  return {ssd, required: margin === null ? null : ssd + margin};
}

function drawSituation(f, meta) {
  const cv = document.getElementById("situation");
  if (!cv) return;
  const ctx = cv.getContext("2d");
  const W = cv.width, H = cv.height;
  const row = (f && f.row) || {};
  ctx.clearRect(0, 0, W, H);
  const x0 = 60, scale = (W - x0 - 20) / SIT.rangeM;          // px per metre
  const cy = H / 2;
  const X = (m) => x0 + m * scale, Y = (m) => cy - m * scale; // m: along the lane / to the left
  // the lane, tinted by the fear level
  const level = sitNum(row.level);
  const lane = SIT.egoWidM * 2.4;
  ctx.fillStyle = level === null ? "#222a32" : SIT.levelColors[Math.max(0, Math.min(4, Math.round(level)))] + "33";
  ctx.fillRect(X(-0.6), Y(lane / 2), (SIT.rangeM + 0.6) * scale, lane * scale);
  ctx.strokeStyle = "#3a4550"; ctx.setLineDash([8, 8]); ctx.lineWidth = 1;
  for (const s of [lane / 2, -lane / 2]) { ctx.beginPath(); ctx.moveTo(X(-0.6), Y(s)); ctx.lineTo(W, Y(s)); ctx.stroke(); }
  ctx.setLineDash([]);
  // metre ticks
  ctx.fillStyle = "#8d99a6"; ctx.font = "20px DejaVu Sans, sans-serif"; ctx.textAlign = "center";
  for (let m = 0; m <= SIT.rangeM; m++) {
    ctx.fillRect(X(m), H - 30, 2, 8);
    ctx.fillText(m + (m === 0 ? " m" : ""), X(m), H - 6);
  }
  // sonar cones, each out to its reading (the range when nothing is in it)
  const labels = [];
  for (const [name, heading, col] of SIT.mounts) {
    const dist = sitNum(row[col + "_m"]);
    const kind = sonarKind(row[col + "_status"], dist);
    const [fill, stroke, text] = SONAR_STYLE[kind];
    const reach = kind === "echo" ? Math.min(dist, SIT.rangeM) : kind === "close" ? 0.12 :
                  name === "front" ? SIT.rangeM : 1.2;
    const mx = 0, my = name === "left" ? SIT.egoWidM / 2 : name === "right" ? -SIT.egoWidM / 2 : 0;
    const h = heading * Math.PI / 180, hb = SIT.halfBeamDeg * Math.PI / 180;
    ctx.beginPath();
    ctx.moveTo(X(mx), Y(my));
    for (let k = 0; k <= 12; k++) {
      const a = h - hb + (2 * hb * k) / 12;
      ctx.lineTo(X(mx + reach * Math.cos(a)), Y(my + reach * Math.sin(a)));
    }
    ctx.closePath();
    ctx.fillStyle = fill; ctx.fill();
    ctx.strokeStyle = stroke; ctx.lineWidth = kind === "echo" || kind === "close" ? 3 : 2;
    if (kind === "nothing" || kind === "none") ctx.setLineDash([4, 4]);
    ctx.stroke(); ctx.setLineDash([]);
    labels.push(`${name}: ${kind === "echo" ? dist.toFixed(2) + " m" : text}`);
  }
  // the ego
  ctx.fillStyle = "#e8edf2";
  ctx.fillRect(X(-SIT.egoLenM), Y(SIT.egoWidM / 2), SIT.egoLenM * scale, SIT.egoWidM * scale);
  ctx.fillStyle = "#101418";
  ctx.beginPath(); ctx.moveTo(X(-0.06), Y(0.08)); ctx.lineTo(X(-0.02), Y(0)); ctx.lineTo(X(-0.06), Y(-0.08)); ctx.fill();
  // stopping distance (eq. 2) and the required gap
  const v = sitNum(row.ego_speed_mps);
  const sd = stoppingDistances(meta || {}, v);
  const vline = (m, color, dash, text, yText) => {
    if (m === null || m < 0) return;
    const xm = X(Math.min(m, SIT.rangeM));
    ctx.strokeStyle = color; ctx.setLineDash(dash); ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(xm, Y(lane / 2 + 0.15)); ctx.lineTo(xm, Y(-lane / 2 - 0.15)); ctx.stroke();
    ctx.setLineDash([]); ctx.fillStyle = color; ctx.textAlign = "left"; ctx.fillText(text, xm + 4, yText);
  };
  if (sd) {
    vline(sd.ssd, "#f6d04d", [], "stop", Y(lane / 2 + 0.2));
    if (sd.required !== null) vline(sd.required, "#f6d04d", [6, 4], "required gap", Y(lane / 2 + 0.5));
  }
  // the motor board's safety envelope, when the log carries it
  const envMm = sitNum(row.envelope_gap_mm);
  const envRule = row.envelope_rule;
  if (envMm !== null && envMm < 65535) {
    vline(envMm / 1000, "#ff6b8b", [2, 3], "envelope" + (envRule && envRule !== "none" ? ": " + envRule : ""),
          Y(-lane / 2 - 0.45));
  }
  // the tracked object at the front gap; one that vanished while close (the daemon keeps it,
  // dead-reckoned with odometry: unknown, not a clear road) outlined at its dead-reckoned gap
  const gap = sitNum(row.front_m);
  const kept = sitNum(row.permanence_gap_m);
  if (gap !== null && gap <= SIT.rangeM) {
    ctx.fillStyle = "#4fb3ff";
    ctx.fillRect(X(gap), Y(SIT.egoWidM / 2), Math.max(4, 0.12 * scale), SIT.egoWidM * scale);
  } else if (kept !== null && kept <= SIT.rangeM) {
    ctx.strokeStyle = "#4fb3ff"; ctx.lineWidth = 3; ctx.setLineDash([6, 4]);
    ctx.strokeRect(X(kept), Y(SIT.egoWidM / 2), Math.max(4, 0.12 * scale), SIT.egoWidM * scale);
    ctx.setLineDash([]);
    labels.push(`kept: ${kept.toFixed(2)} m (vanished, dead-reckoned)`);
  }
  // the bench's true gap
  const tn = f && f.truthNow;
  const tg = tn ? sitNum(tn.gap_m) : null;
  if (tg !== null && tg <= SIT.rangeM) {
    ctx.strokeStyle = "#c58cff"; ctx.lineWidth = 2; ctx.setLineDash([3, 3]);
    ctx.strokeRect(X(tg), Y(SIT.egoWidM / 2 + 0.04), Math.max(4, 0.12 * scale), (SIT.egoWidM + 0.08) * scale);
    ctx.setLineDash([]);
  }
  cv.dataset.front = gap === null ? "" : gap.toFixed(3);
  cv.dataset.drawn = String((Number(cv.dataset.drawn) || 0) + 1);
  const legend = document.getElementById("situation-text");
  if (legend) {
    const parts = labels.concat(sd ? [`stopping distance ${sd.ssd.toFixed(2)} m`] : ["stopping distance: unknown"]);
    if (tg !== null) parts.push(`true gap ${tg.toFixed(2)} m`);
    const text = parts.join(" · ");
    if (legend.textContent !== text) legend.textContent = text;
  }
}
