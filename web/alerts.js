// rownav alerts on the dashboard: the most severe active alert in a banner coloured by its
// severity, with Take over and Acknowledge (and an alert's own answers: continue or end the field); a sound (Web Audio, enabled by the operator's first
// click, with a toggle); and, for an operator not looking, the tab's title, a browser
// notification (permission asked on a click) and vibration. Plain ES module, no build step.
const $ = (id) => document.getElementById(id);
const TITLE = document.title;
const RANK = { notice: 0, warning: 1, takeover_request: 2 };
const LABEL = { notice: "notice", warning: "warning", takeover_request: "take over" };
const CHOICE = { continue: "Continue the field", end: "End the field here" };

export const sound = { ctx: null, on: localStorage.getItem("rownav-sound") !== "off", beeps: 0, timer: null, pattern: null };
export const shownLog = [];  // {id, severity, shown_at, sent}: when each alert reached the screen (for the tests)
let controls = null;
let shown = null;  // the alert the banner shows: {id, severity}
const notified = new Set();

function audio() {
  // created (or resumed) on a user gesture: browsers keep an AudioContext suspended until then
  if (!sound.ctx) {
    const Ctx = window.AudioContext || window.webkitAudioContext;
    if (!Ctx) return null;
    sound.ctx = new Ctx();
  }
  if (sound.ctx.state === "suspended") sound.ctx.resume();
  return sound.ctx;
}

function beep(freq, seconds) {
  const ctx = sound.ctx;
  if (!ctx || ctx.state !== "running" || !sound.on) return;
  const osc = ctx.createOscillator(), gain = ctx.createGain();
  osc.type = "square"; osc.frequency.value = freq;
  gain.gain.setValueAtTime(0.0001, ctx.currentTime);
  gain.gain.exponentialRampToValueAtTime(0.25, ctx.currentTime + 0.02);
  gain.gain.exponentialRampToValueAtTime(0.0001, ctx.currentTime + seconds);
  osc.connect(gain).connect(ctx.destination);
  osc.start(); osc.stop(ctx.currentTime + seconds + 0.05);
  sound.beeps += 1;
}

function play(pattern) {
  // a warning calls every 2 s until acknowledged; a takeover request every 0.6 s until acted on
  if (sound.pattern === pattern) return;
  clearInterval(sound.timer); sound.timer = null; sound.pattern = pattern;
  if (!pattern) return;
  const [freq, secs, every] = pattern === "takeover_request" ? [880, 0.25, 600] : [660, 0.18, 2000];
  beep(freq, secs);
  sound.timer = setInterval(() => beep(freq, secs), every);
}

function notify(a) {
  if (notified.has(`${a.id}:${a.severity}`)) return;
  notified.add(`${a.id}:${a.severity}`);
  if (!document.hidden) return;
  if ("Notification" in window && Notification.permission === "granted") {
    try { new Notification(`rownav: ${LABEL[a.severity]}`, { body: a.cause, tag: `rownav-alert-${a.id}`, requireInteraction: a.severity === "takeover_request" }); } catch (e) { /* not allowed here */ }
  }
  if (navigator.vibrate) navigator.vibrate(a.severity === "takeover_request" ? [400, 150, 400, 150, 400] : [250]);
}

export function update(s) {
  const alerts = (s.alerts || []).slice().sort((a, b) => RANK[b.severity] - RANK[a.severity] || b.t - a.t);
  const a = alerts.find((x) => x.severity !== "notice") || null;
  const box = $("alert");
  box.hidden = !a;
  if (!a) {
    shown = null; play(null); document.title = TITLE;
    return;
  }
  box.dataset.severity = a.severity;
  box.dataset.id = String(a.id);
  $("alert-severity").textContent = LABEL[a.severity];
  $("alert-text").textContent = a.cause;  // text, never markup
  $("alert-ack").hidden = a.severity === "takeover_request" || a.acknowledged;
  choices(a);
  $("alert-takeover").hidden = s.mode === "manual";
  const calling = !a.acknowledged;
  document.title = calling ? `${a.severity === "takeover_request" ? "⛔" : "⚠"} ${LABEL[a.severity]}: ${a.cause} · ${TITLE}` : TITLE;
  play(calling ? a.severity : null);
  if (calling) notify(a);
  if (!shown || shown.id !== a.id || shown.severity !== a.severity) shownLog.push({ id: a.id, severity: a.severity, shown_at: Date.now() / 1000, sent: s.sent });
  shown = { id: a.id, severity: a.severity };
}

function choices(a) {
  // the answers an alert offers, as buttons (rebuilt only when the alert changes)
  const box = $("alert-choices");
  const key = `${a.id}:${(a.choices || []).join(",")}`;
  if (box.dataset.key === key) return;
  box.dataset.key = key;
  box.replaceChildren(...(a.choices || []).map((c) => {
    const b = document.createElement("button");
    b.type = "button"; b.className = `choice choice-${c}`; b.dataset.choice = c; b.textContent = CHOICE[c] || c;
    b.addEventListener("click", () => controls.api(`/api/alerts/${a.id}/choose`, { choice: c }));
    return b;
  }));
}

function toggleSound() {
  sound.on = !sound.on;
  localStorage.setItem("rownav-sound", sound.on ? "on" : "off");
  showSound();
  if (sound.on) { audio(); beep(660, 0.08); }
}

function showSound() {
  const b = $("sound-toggle");
  b.setAttribute("aria-pressed", String(sound.on));
  b.textContent = sound.on ? "🔔 sound on" : "🔕 sound off";
}

export function initAlerts(c) {
  controls = c;
  showSound();
  // the first click anywhere enables the sound (and asks for notifications, once)
  document.addEventListener("pointerdown", () => {
    audio();
    if ("Notification" in window && Notification.permission === "default") Notification.requestPermission().catch(() => {});
  }, { once: false, capture: true });
  $("sound-toggle").addEventListener("click", toggleSound);
  $("alert-takeover").addEventListener("click", () => controls.takeover());
  $("alert-ack").addEventListener("click", () => { if (shown) controls.api(`/api/alerts/${shown.id}/ack`); });
  document.addEventListener("visibilitychange", () => { if (!document.hidden && !shown) document.title = TITLE; });
}
