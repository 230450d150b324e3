// rownav operator dashboard: live state over a WebSocket, the camera pulled frame by frame
// (web/link.js), controls over the token-protected API. Plain ES module, no build step.
import { drawTramlines } from "/web/fieldmap.js";
import { initAlerts, shownLog, sound, update as showAlerts } from "/web/alerts.js";
import { initGamepad, pad as gamepad } from "/web/gamepad.js";
import { initJob, openForm, resumeFromUrl, resumeJob, update as showProgress } from "/web/job.js";
import { initLink, link, mergeState, resetState, stateUrl } from "/web/link.js";

const $ = (id) => document.getElementById(id);
const state = { last: null, field: null, track: [], timeline: [], plots: [], config: null, teleop: null, manualMine: false };
const operator = localStorage.getItem("rownav-operator") || `op-${Math.random().toString(36).slice(2, 6)}`;
localStorage.setItem("rownav-operator", operator);
// the palette, the robot's footprint, the row-done rule and the teleop dead-man time come from
// /api/config (the navigator's own definitions); the planned path comes with each state
function colour(label) {
  const c = (state.config && state.config.colours) || { states: {}, modes: {} };
  return c.states[label] || c.modes[label] || "#3b4d45";
}

// ---- token and commands ------------------------------------------------------------------
function token() { return sessionStorage.getItem("rownav-token") || ""; }
function showTokenState() {
  const ok = !!token();
  $("token-form").hidden = ok;
  $("token-ok").hidden = !ok;
}
$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const t = $("token-input").value.trim();
  if (t) sessionStorage.setItem("rownav-token", t);
  $("token-input").value = "";
  showTokenState();
});
$("token-clear").addEventListener("click", (e) => { e.preventDefault(); sessionStorage.removeItem("rownav-token"); showTokenState(); });

let toastTimer = null;
function toast(text, error = false) {
  const t = $("toast");
  t.textContent = text;
  t.className = error ? "toast error" : "toast";
  t.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { t.hidden = true; }, 2500);
}

// manual control is a lease the server issues on takeover; teleop and release present it
function lease() { return sessionStorage.getItem("rownav-lease") || ""; }
function setLease(id, seq = 0) {
  if (id) { sessionStorage.setItem("rownav-lease", id); sessionStorage.setItem("rownav-lease-seq", String(seq)); }
  else { sessionStorage.removeItem("rownav-lease"); sessionStorage.removeItem("rownav-lease-seq"); }
}
function leaseSeq() { return Number(sessionStorage.getItem("rownav-lease-seq") || 0); }

async function api(path, body = null, quiet = false) {
  if (!token()) { toast("enter the control token first", true); return null; }
  try {
    const headers = { "Authorization": `Bearer ${token()}`, "X-Operator": encodeURIComponent(operator), "Content-Type": "application/json" };
    if (lease()) headers["X-Lease"] = lease();
    const r = await fetch(path, {
      method: "POST",
      headers,
      body: body ? JSON.stringify(body) : null,
    });
    const data = await r.json().catch(() => ({}));
    if (r.status === 401) { sessionStorage.removeItem("rownav-token"); showTokenState(); toast("wrong token", true); return null; }
    if (!r.ok) {
      if (path === "/api/teleop" && r.status === 409) setLease(null);  // the lease is gone (stop, e-stop, fault)
      if (!quiet) toast(data.message || data.detail || `refused (${r.status})`, true);
      return null;
    }
    if (path === "/api/takeover") setLease(data.lease, data.lease_seq);
    if (path === "/api/release") setLease(null);
    if (!quiet && data.message && data.message !== "teleop") toast(data.message);
    return data;
  } catch (err) {
    if (!quiet) toast(`supervisor unreachable: ${err}`, true);
    return null;
  }
}
async function post(path, body) {
  // a command whose refusal the caller shows itself (the Start form): {ok, status, data}
  if (!token()) { toast("enter the control token first", true); return null; }
  try {
    const headers = { "Authorization": `Bearer ${token()}`, "X-Operator": encodeURIComponent(operator), "Content-Type": "application/json" };
    const r = await fetch(path, { method: "POST", headers, body: JSON.stringify(body) });
    if (r.status === 401) { sessionStorage.removeItem("rownav-token"); showTokenState(); toast("wrong token", true); return null; }
    return { ok: r.ok, status: r.status, data: await r.json().catch(() => ({})) };
  } catch (err) {
    toast(`supervisor unreachable: ${err}`, true);
    return null;
  }
}
$("btn-start").onclick = () => openForm();
$("btn-pause").onclick = () => api("/api/pause");
$("btn-resume").onclick = () => api("/api/resume");
$("btn-stop").onclick = () => api("/api/stop");
$("btn-takeover").onclick = () => api("/api/takeover");
$("btn-release").onclick = () => { stopTeleop(); api("/api/release"); };
$("btn-estop").onclick = () => api("/api/estop");
$("btn-estop-reset").onclick = () => api("/api/estop/reset");
document.addEventListener("keydown", (e) => {
  if (e.code === "Space" && !["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName)) { e.preventDefault(); api("/api/estop"); }
});

// ---- takeover pad: drives while held, stops on release -------------------------------------
const pad = $("pad");
function setTeleop(v, w) {
  const lim = state.config || { max_linear: 1.0, max_angular: 1.5 };
  const vv = Math.max(-0.5, Math.min(0.5, v)) * Math.min(1, lim.max_linear / 0.5);
  const ww = Math.max(-1.0, Math.min(1.0, w)) * Math.min(1, lim.max_angular / 1.0);
  state.teleop = { v: vv, w: ww };
}
async function beginTeleop() {
  if (state.teleopTimer) return;
  const mode = state.last && state.last.mode;
  if (mode !== "manual" || !lease()) {
    const r = await api("/api/takeover");
    if (!r) return;
  }
  pad.classList.add("active");
  const send = () => { if (state.teleop) api("/api/teleop", state.teleop, true); };
  send();
  const deadman = state.config && state.config.teleop_timeout_s;
  state.teleopTimer = setInterval(send, deadman ? Math.max(50, Math.min(100, 1000 * deadman / 3)) : 100);  // well inside the dead-man time
}
function stopTeleop() {
  if (state.teleopTimer) { clearInterval(state.teleopTimer); state.teleopTimer = null; }
  if (pad.classList.contains("active")) api("/api/teleop", { v: 0, w: 0 }, true);
  state.teleop = null;
  pad.classList.remove("active");
  $("pad-dot").style.left = "calc(50% - 13px)"; $("pad-dot").style.top = "calc(50% - 13px)";
}
function padVector(e) {
  const r = pad.getBoundingClientRect();
  const dx = (e.clientX - r.left) / r.width * 2 - 1, dy = (e.clientY - r.top) / r.height * 2 - 1;
  $("pad-dot").style.left = `${(dx + 1) / 2 * r.width - 13}px`;
  $("pad-dot").style.top = `${(dy + 1) / 2 * r.height - 13}px`;
  setTeleop(-dy * 0.5, -dx * 1.0);
}
pad.addEventListener("pointerdown", (e) => { pad.setPointerCapture(e.pointerId); padVector(e); beginTeleop(); });
pad.addEventListener("pointermove", (e) => { if (state.teleopTimer || pad.hasPointerCapture(e.pointerId)) padVector(e); });
for (const ev of ["pointerup", "pointercancel", "lostpointercapture"]) pad.addEventListener(ev, stopTeleop);
const keys = new Set();
const KEYMAP = { ArrowUp: [1, 0], KeyW: [1, 0], ArrowDown: [-1, 0], KeyS: [-1, 0], ArrowLeft: [0, 1], KeyA: [0, 1], ArrowRight: [0, -1], KeyD: [0, -1] };
function keyTeleop() {
  let v = 0, w = 0;
  for (const k of keys) { v += KEYMAP[k][0]; w += KEYMAP[k][1]; }
  setTeleop(0.3 * Math.sign(v), 0.6 * Math.sign(w));
}
document.addEventListener("keydown", (e) => {
  if (!(e.code in KEYMAP) || ["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName) || $("job-dialog").open) return;
  e.preventDefault();
  if (keys.has(e.code)) return;
  keys.add(e.code); keyTeleop(); beginTeleop();
});
document.addEventListener("keyup", (e) => {
  if (!(e.code in KEYMAP)) return;
  keys.delete(e.code);
  if (keys.size === 0) stopTeleop(); else keyTeleop();
});
window.addEventListener("blur", () => { keys.clear(); stopTeleop(); });

// ---- live state -----------------------------------------------------------------------------
function connect() {
  resetState();  // a new socket starts with a whole state
  const ws = new WebSocket(stateUrl(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws/state?ack=1`));
  ws.onmessage = (m) => {  // drawn, then acked: the server sends the next state only now, so a slow page never lags
    const s = mergeState(JSON.parse(m.data), m.data.length); noteArrival(s); update(s);
    if (ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify({ ack: s.seq }));
  };
  ws.onclose = () => { $("event").textContent = "connection lost: reconnecting…"; setTimeout(connect, 1000); };
}

// the age of the state drawn: the navigator-to-server part (latency_s) plus the server-to-page
// part, measured against the fastest transit seen so far (so the two clocks need not agree)
let clockOffset = Infinity;
function noteArrival(s) {
  if (s.server_time == null) return;
  const gap = Date.now() / 1000 - s.server_time;
  clockOffset = Math.min(clockOffset, gap);
  s.age_s = Math.max(0, gap - clockOffset) + (s.latency_s || 0);
}
setInterval(() => {  // a state that stops coming ages on screen
  const s = state.last;
  if (!s || s.server_time == null || !isFinite(clockOffset)) return;
  const age = Math.max(0, Date.now() / 1000 - s.server_time - clockOffset) + (s.latency_s || 0);
  $("state-age").textContent = fmt(1000 * age, 0);
  $("state-age-wrap").classList.toggle("stale", age > 1.0);
  cameraStale(s, age);
}, 250);

// the camera panel says when its picture is not live: the MJPEG stream keeps the last frame
// and its caption, which must not pass for the present
function cameraStale(s, age) {
  let why = null;
  if (age > 1.0) why = `no state for ${age.toFixed(1)} s`;
  else if (s.mode === "fault") why = `fault: ${s.cause || "navigator"}`;
  else if (s.lamps && !s.lamps.camera) why = s.sensor_fault || "no camera frames";
  const el = $("camera-stale");
  el.hidden = !why;
  el.textContent = why ? `camera stale · ${why}` : "";
  $("camera").classList.toggle("stale", !!why);
}

function fmt(v, nd = 2) { return v === null || v === undefined ? "–" : Number(v).toFixed(nd); }

function update(s) {
  const prev = state.last;
  state.last = s;
  const mode = s.mode;
  $("mode-badge").textContent = mode; $("mode-badge").className = `badge mode-${mode}`;
  const fsm = s.fsm_state ? `switch ${s.fsm_state}` : (s.behaviour || "idle").replace("_", " ");
  $("fsm-badge").textContent = fsm;
  $("fsm-badge").style.background = colour(s.fsm_state || (s.behaviour === "row_following" ? "following" : mode));
  $("row-index").textContent = `${(s.row_index || 0) + 1}`;
  $("direction").textContent = s.direction ? `${s.direction}${s.direction_source ? " (" + s.direction_source + ")" : ""}` : "–";
  $("event").textContent = s.event || "";
  showAlerts(s);
  showProgress(s);
  const notice = s.notice;  // typed: its severity and message, never parsed from the text
  const warn = notice ? notice.message : "";
  $("warning").hidden = !warn; $("warning").textContent = warn ? `⚠ ${warn}` : ""; $("warning").title = warn;
  $("warning").dataset.severity = notice ? notice.severity : "";
  for (const [k, on] of Object.entries(s.lamps || {})) { const el = $(`lamp-${k}`); if (el) el.classList.toggle("on", !!on); }
  $("fps").textContent = fmt(s.fps, 1);
  sensorLamps(s);
  const sensor = s.fault_sensor;  // which sensor the fault is of (typed, not read from the text)
  $("lamp-camera").title = sensor === "camera" || sensor === "depth" ? s.sensor_fault : "camera";
  $("lamp-odometry").title = sensor === "odometry" ? s.sensor_fault : "odometry";
  $("robot-kind").textContent = s.robot || "sim";
  $("cmd-latency-wrap").hidden = s.latency_ms == null;
  $("cmd-latency").textContent = fmt(s.latency_ms, 0);
  $("cmd-v").textContent = fmt(s.cmd.v); $("cmd-w").textContent = fmt(s.cmd.w);
  const p = s.perception || {};
  $("dtheta").textContent = fmt(p.dtheta_deg, 1); $("dl").textContent = fmt(p.dl_px, 0);
  $("eor").textContent = p.eor_distance_m != null ? `${fmt(p.eor_distance_m, 1)} m` : "–";
  $("similarity").textContent = fmt(p.similarity, 2);
  $("spacing").textContent = p.row_spacing_m != null ? `${fmt(p.row_spacing_m, 2)} m` : "–";
  $("latency").textContent = s.latency_s != null ? fmt(1000 * s.latency_s, 0) : "–";
  $("estop-banner").hidden = mode !== "estop";
  if (mode !== "manual" && lease() && s.seq > leaseSeq()) setLease(null);  // a state after the takeover: manual ended
  const manualMine = mode === "manual" && !!lease();
  $("btn-start").disabled = ["auto", "paused", "manual", "estop"].includes(mode);
  $("btn-pause").disabled = mode !== "auto";
  $("btn-resume").disabled = mode !== "paused";
  $("btn-stop").disabled = mode === "idle";
  $("btn-release").disabled = mode !== "manual";
  $("btn-takeover").disabled = mode === "estop" || (mode === "manual" && !manualMine);
  $("btn-takeover").title = mode === "manual" && !manualMine ? `manual control is held by ${s.manual_by}` : "";
  lightbar(p);
  if (s.t !== undefined && (!prev || s.t !== prev.t)) {
    state.plots.push([s.t, p.dtheta_deg, p.dl_px, s.cmd.w]);
    while (state.plots.length && s.t - state.plots[0][0] > 30) state.plots.shift();
    const label = s.fsm_state || (s.behaviour === "row_following" ? "following" : mode);
    const tl = state.timeline;
    if (!tl.length || tl[tl.length - 1][1] !== label) tl.push([s.t, label]);
    while (tl.length > 2 && s.t - tl[1][0] > 120) tl.shift();
    const pt = s.pose_true || s.pose;
    if (["auto", "paused", "manual"].includes(mode)) {
      const last = state.track[state.track.length - 1];
      if (!last || Math.hypot(last[0] - pt.x, last[1] - pt.y) > 0.02) state.track.push([pt.x, pt.y]);
    }
  }
  if (prev && prev.mode !== "auto" && mode === "auto" && ["idle", "done", "fault", "estop"].includes(prev.mode)) state.track = [];
  if (s.last_run && (!prev || !prev.last_run || prev.last_run.id !== s.last_run.id)) { figures(s.last_run); recordings(); }
  drawPlots(); drawMap(); drawTimeline();
}

function lightbar(p) {
  const bar = $("lightbar");
  if (!bar.children.length) for (let i = 0; i < 25; i++) { const e = document.createElement("i"); if (i === 12) e.className = "c"; bar.appendChild(e); }
  const leds = bar.children;
  for (const e of leds) e.classList.remove("on", "warn", "bad");
  const x = p.lateral_m;
  if (x === null || x === undefined) { $("xte-text").textContent = "no row"; return; }
  // AgOpenGPS-style: LEDs light towards where to steer; 2 cm per LED
  const n = Math.max(-12, Math.min(12, Math.round(-x / 0.02)));
  const cls = Math.abs(x) > 0.1 ? "bad" : Math.abs(x) > 0.04 ? "warn" : "";
  const lo = Math.min(12, 12 + n), hi = Math.max(12, 12 + n);
  for (let i = lo; i <= hi; i++) { leds[i].classList.add("on"); if (cls) leds[i].classList.add(cls); }
  $("xte-text").textContent = `${x >= 0 ? "◀" : "▶"} ${fmt(Math.abs(100 * x), 1)} cm`;
}

function drawPlots() {
  const c = $("plots"), g = c.getContext("2d"), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const lanes = [["Δθ (°)", 1, 10, "#d55e00"], ["ΔL (px)", 2, 60, "#0072b2"], ["ω (rad/s)", 3, 0.8, "#009e73"]];
  const pts = state.plots; const lh = H / lanes.length;
  const t1 = pts.length ? pts[pts.length - 1][0] : 0, t0 = t1 - 30;
  lanes.forEach(([name, idx, range, col], k) => {
    const y0 = k * lh + lh / 2;
    g.strokeStyle = "#ddd"; g.beginPath(); g.moveTo(0, y0); g.lineTo(W, y0); g.stroke();
    g.fillStyle = "#555"; g.font = "11px system-ui"; g.fillText(`${name} ±${range}`, 4, k * lh + 12);
    g.strokeStyle = col; g.lineWidth = 1.5; g.beginPath();
    let started = false;
    for (const p of pts) {
      const v = p[idx];
      if (v === null || v === undefined) { started = false; continue; }
      const x = (p[0] - t0) / 30 * W, y = y0 - Math.max(-1, Math.min(1, v / range)) * (lh / 2 - 4);
      if (!started) { g.moveTo(x, y); started = true; } else g.lineTo(x, y);
    }
    g.stroke();
  });
}

function drawTimeline() {
  const c = $("timeline"), g = c.getContext("2d"), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const tl = state.timeline; if (!tl.length || !state.last) return;
  const t1 = state.last.t, t0 = t1 - 120;
  for (let i = 0; i < tl.length; i++) {
    const a = Math.max(t0, tl[i][0]), b = i + 1 < tl.length ? tl[i + 1][0] : t1;
    if (b < t0) continue;
    const x0 = (a - t0) / 120 * W, x1 = (b - t0) / 120 * W;
    g.fillStyle = colour(tl[i][1]); g.fillRect(x0, 8, Math.max(1, x1 - x0), H - 20);
    if (x1 - x0 > 22) { g.fillStyle = "#000"; g.font = "11px system-ui"; g.fillText(tl[i][1], x0 + 3, H - 16); }
  }
  g.fillStyle = "#555"; g.font = "10px system-ui"; g.fillText("state, last 2 min", 4, H - 2);
}

function drawMap() {
  const c = $("map"), g = c.getContext("2d"), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const f = state.field; if (!f) { drawTrackOnly(g, W, H); return; }
  const xs = [-f.headland, f.row_length + f.headland];
  const ys = f.rows.flat().map((p) => p[1]);
  const y0 = Math.min(...ys) - f.verge - f.row_spacing, y1 = Math.max(...ys) + f.verge + f.row_spacing;
  const sc = Math.min((W - 20) / (xs[1] - xs[0]), (H - 20) / (y1 - y0));
  const X = (x) => 10 + (x - xs[0]) * sc, Y = (y) => H - 10 - (y - y0) * sc;
  g.fillStyle = "#efe9dc"; g.fillRect(X(xs[0]), Y(y1), (xs[1] - xs[0]) * sc, (y1 - y0) * sc);
  g.strokeStyle = "#c8b48c"; g.setLineDash([4, 4]);
  for (const x of [0, f.row_length]) { g.beginPath(); g.moveTo(X(x), Y(y0)); g.lineTo(X(x), Y(y1)); g.stroke(); }
  g.setLineDash([]);
  drawTramlines(g, f, X, Y);
  const done = rowsDone(f);
  f.rows.forEach((r, i) => {
    g.strokeStyle = done[i] ? "#2e8b57" : "#a9c9a9"; g.lineWidth = done[i] ? 3 : 1.5;
    g.beginPath(); g.moveTo(X(r[0][0]), Y(r[0][1])); g.lineTo(X(r[1][0]), Y(r[1][1])); g.stroke();
  });
  g.strokeStyle = "#d62728"; g.lineWidth = 1.5; g.beginPath();
  state.track.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))));
  g.stroke();
  const s = state.last; if (!s) return;
  const pt = s.pose_true || s.pose;
  const path = s.planned_path;
  if (path && path.length >= 2) { g.strokeStyle = "#2d6cdf"; g.setLineDash([6, 4]); g.lineWidth = 2; g.beginPath(); path.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1])))); g.stroke(); g.setLineDash([]); }
  g.save(); g.translate(X(pt.x), Y(pt.y)); g.rotate(-pt.yaw);
  const body = state.config && state.config.robot;
  if (body) { g.fillStyle = "#e67e22"; g.fillRect(-body.length / 2 * sc, -body.width / 2 * sc, body.length * sc, body.width * sc); }
  g.fillStyle = "#222"; g.beginPath(); g.moveTo(0.35 * sc, 0); g.lineTo(0.15 * sc, -0.12 * sc); g.lineTo(0.15 * sc, 0.12 * sc); g.fill();
  g.restore();
  g.fillStyle = "#555"; g.font = "11px system-ui";
  const look = state.config && state.config.look === "real" ? " · real look" : "";
  g.fillText(`${done.filter(Boolean).length}/${f.rows.length} rows done · ${f.name}${look}`, 12, 16);
}

function drawTrackOnly(g, W, H) {
  // a robot in a real field: no map, only the driven track around the robot, with a 1 m grid
  const s = state.last;
  const pts = state.track.slice();
  if (s) { const p = s.pose_true || s.pose; pts.push([p.x, p.y]); }
  if (!pts.length) pts.push([0, 0]);
  const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
  const cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = (Math.min(...ys) + Math.max(...ys)) / 2;
  const span = Math.max(4, Math.max(...xs) - Math.min(...xs) + 2, (Math.max(...ys) - Math.min(...ys) + 2) * W / H);
  const sc = (W - 20) / span;
  const X = (x) => W / 2 + (x - cx) * sc, Y = (y) => H / 2 - (y - cy) * sc;
  g.strokeStyle = "#e6e1d6"; g.lineWidth = 1;
  for (let x = Math.floor(cx - span); x <= cx + span; x++) { g.beginPath(); g.moveTo(X(x), 0); g.lineTo(X(x), H); g.stroke(); }
  for (let y = Math.floor(cy - span); y <= cy + span; y++) { g.beginPath(); g.moveTo(0, Y(y)); g.lineTo(W, Y(y)); g.stroke(); }
  g.strokeStyle = "#d62728"; g.lineWidth = 1.5; g.beginPath();
  state.track.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))));
  g.stroke();
  if (s) {
    const p = s.pose_true || s.pose, body = state.config && state.config.robot;
    g.save(); g.translate(X(p.x), Y(p.y)); g.rotate(-p.yaw);
    if (body) { g.fillStyle = "#e67e22"; g.fillRect(-body.length / 2 * sc, -body.width / 2 * sc, body.length * sc, body.width * sc); }
    g.restore();
  }
  g.fillStyle = "#555"; g.font = "11px system-ui";
  g.fillText("no field map (a real field): the odometry track, 1 m grid", 12, 16);
}

function sensorLamps(s) {
  // one lamp per topic of a robot on the wire; its title says the rate and the age
  const box = $("sensor-lamps"), list = s.sensors || [];
  box.hidden = !list.length;
  for (const x of list) {
    let el = document.getElementById(`lamp-topic-${x.name}`);
    if (!el) {
      el = document.createElement("span"); el.className = "lamp"; el.id = `lamp-topic-${x.name}`;
      el.textContent = { camera_info: "info", ground_truth: "truth", color: "rgb" }[x.name] || x.name;
      box.appendChild(el);
    }
    const status = x.status || (x.ok ? "ok" : "silent");  // waiting (discovery), ok, silent: three colours
    el.classList.toggle("on", status === "ok");
    el.classList.toggle("waiting", status === "waiting");
    el.dataset.status = status;
    const heard = x.age_s == null
      ? (x.publishers ? "waiting: publisher found, no sample yet" : "waiting: no publisher found")
      : `last ${fmt(1000 * x.age_s, 0)} ms ago${status === "silent" ? " (silent)" : ""}`;
    el.title = `${x.topic}: ${fmt(x.rate_hz, 1)} Hz, ${heard}`;
  }
}

function rowsDone(f) {
  // the navigator's row-done parameters (/api/config row_done), applied to the whole driven track (the trial scores each pass)
  const rule = state.config && state.config.row_done;
  if (!rule) return f.rows.map(() => false);
  return f.rows.map((r) => {
    const a = Math.min(r[0][0], r[1][0]), b = Math.max(r[0][0], r[1][0]);
    const bins = new Uint8Array(Math.max(1, Math.ceil((b - a) / rule.bin_m)));
    for (const p of state.track) {
      if (p[0] < a || p[0] > b) continue;
      const yr = r[0][1] + (r[1][1] - r[0][1]) * (p[0] - r[0][0]) / ((r[1][0] - r[0][0]) || 1);
      if (Math.abs(p[1] - yr) <= f.row_spacing * rule.corridor_share) bins[Math.min(bins.length - 1, Math.floor((p[0] - a) / rule.bin_m))] = 1;
    }
    return bins.reduce((n, v) => n + v, 0) >= rule.full_share * bins.length;
  });
}

function figures(run) {
  const rows = [["outcome", run.outcome + (run.cause ? ` (${run.cause})` : "")], ["coverage", run.coverage_pct != null ? `${run.coverage_pct} %` : "–"],
    ["rows", run.rows_traversed != null ? `${run.rows_traversed}/${run.rows_total}` : "–"], ["switches", run.switches ?? "–"],
    ["cross-track", run.xte_median_cm != null ? `${run.xte_median_cm} cm` : "–"], ["heading", run.heading_median_deg != null ? `${run.heading_median_deg}°` : "–"],
    ["duration", `${Math.round(run.duration_s)} s`], ["interventions", run.interventions_n ?? "–"]];
  // built as nodes with textContent: what the server echoes (a cause with an operator's name) is text, never markup
  const box = $("figures"), h = document.createElement("h3"), dl = document.createElement("dl");
  h.textContent = "Last run";
  for (const [k, v] of rows) {
    const dt = document.createElement("dt"), dd = document.createElement("dd");
    dt.textContent = k; dd.textContent = String(v);
    dl.append(dt, dd);
  }
  const review = document.createElement("a");
  review.href = `/runs/${encodeURIComponent(run.id)}`; review.textContent = "review this run";
  box.replaceChildren(h, dl, review);
}

async function recordings() {
  try {
    const list = await (await fetch("/api/recordings")).json();
    const tb = $("recordings").querySelector("tbody");
    tb.replaceChildren();
    for (const r of list.slice(0, 30)) {
      const tr = document.createElement("tr");
      const size = r.rrd_bytes ? `${(r.rrd_bytes / 1e6).toFixed(1)} MB` : "–";
      const idCell = document.createElement("td"), page = document.createElement("a");
      page.href = `/runs/${encodeURIComponent(r.id)}`; page.textContent = r.id; page.title = "review this run"; idCell.appendChild(page); tr.appendChild(idCell);
      const cells = [r.field, (r.duration_s / 60).toFixed(1), r.outcome, r.coverage_pct != null ? `${r.coverage_pct} %` : "–"];
      for (const v of cells) { const td = document.createElement("td"); td.textContent = v ?? "–"; tr.appendChild(td); }
      const td = document.createElement("td");
      if (r.rrd_bytes) { const a = document.createElement("a"); a.href = `/api/recordings/${encodeURIComponent(r.id)}`; a.textContent = size; td.appendChild(a); } else td.textContent = "–";
      tr.appendChild(td);
      const resume = document.createElement("td");  // a stopped field run goes on at its next row
      if (r.resume_at != null && !r.resumed_by) {
        const b = document.createElement("button"); b.type = "button"; b.className = "resume"; b.textContent = `resume at row ${r.resume_at}`;
        b.addEventListener("click", () => openForm(resumeJob(r))); resume.appendChild(b);
      }
      tr.appendChild(resume); tb.appendChild(tr);
    }
  } catch (err) { /* the list is refreshed again later */ }
}

async function boot() {
  showTokenState();
  try { state.config = await (await fetch("/api/config")).json(); } catch (e) { state.config = null; }
  if (state.config && state.config.version) $("version").textContent = state.config.version;
  if (state.config && state.config.viser_url) { $("viser-link").href = state.config.viser_url; $("viser-link").hidden = false; }
  if (state.config && state.config.rerun_url) { $("rerun-link").href = state.config.rerun_url; $("rerun-link").hidden = false; }
  for (let i = 0; i < 60 && !state.field; i++) {
    const r = await fetch("/api/field");
    if (r.ok) state.field = await r.json();
    else if (r.status === 404) break;  // a robot in a real field: no map to wait for
    else await new Promise((res) => setTimeout(res, 500));
  }
  try { state.track = (await (await fetch("/api/track")).json()).points; } catch (e) { state.track = []; }
  recordings();
  setInterval(recordings, 10000);
  connect();
  resumeFromUrl();
}
function toggleTakeover() {
  const s = state.last;
  if (s && s.mode === "manual" && lease()) { stopTeleop(); api("/api/release"); } else api("/api/takeover");
}
initAlerts({ api, takeover: () => api("/api/takeover") });
initJob({ post, toast, config: () => state.config || {} });
initGamepad({ api, setTeleop, beginTeleop, stopTeleop, toggleTakeover });
initLink();
window.rownav = { state, update, cameraStale, sound, gamepad, shownLog, link };  // for the browser console and the tests
boot();
