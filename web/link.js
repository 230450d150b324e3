// The dashboard over a field link (a phone on the robot's Wi-Fi, a tablet on a mobile link): the
// camera pulled frame by frame at the quality and size the link drains, and the state merged
// from what changed. `?link=full` on the page's address turns both off (the MJPEG stream and
// the whole state each time), for comparison.

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
export const full = params.get("link") === "full";

// [width px (0: as sent), JPEG quality (0: as sent)], best first
const LEVELS = [[0, 0], [0, 60], [480, 50], [400, 45], [320, 40], [256, 35], [192, 30], [160, 25]];
const LOW_DATA_LEVEL = 4;  // "low data": at most this picture...
const LOW_DATA_INTERVAL_MS = 250;  // ...at most 4 frames a second, one request at a time
const TRANSIT_BUDGET_MS = 400;  // a frame slower than this on the wire: the link is full, step down
const viewer = `v${Math.random().toString(36).slice(2, 10)}`;

export const link = {
  low: localStorage.getItem("rownav-low-data") === "1",
  level: 0, frames: 0, dropped: 0, bytes: 0, stateBytes: 0, states: 0, fps: 0, kBps: 0, transitMs: null, seq: -1,
  shown: [],  // page times (ms) of the last frames drawn
  pin: null,  // a level held whatever the link drains (the console, the tests)
};

// ---- the state: whole, then what changed ---------------------------------------------------
let merged = null;
export function stateUrl(base) { return full ? base : `${base}&delta=1`; }
export function mergeState(msg, size) {
  link.states += 1; link.stateBytes += size || 0;
  if (!msg.delta) { merged = msg; return { ...msg }; }
  const s = { ...(merged || {}), ...msg.delta };
  for (const k of msg.gone || []) delete s[k];
  merged = s;
  return { ...s };
}
export function resetState() { merged = null; }

// ---- the camera ---------------------------------------------------------------------------
const recent = [];  // [page ms, bytes, transit ms] of the frames at this level (the adaptation's)
const taken = [];  // [page ms, bytes] of every frame of the last 2 s (the figures shown)
let upSince = 0;
const floors = [];  // [page ms, transit ms]

function adapt(now) {
  while (recent.length && now - recent[0][0] > 2000) recent.shift();
  if (link.pin !== null) { link.level = link.pin; return; }
  const last = recent.slice(-4);
  if (!last.length) return;
  const transit = last.reduce((a, r) => a + r[2], 0) / last.length;
  link.transitMs = Math.round(transit);
  // the round trip is a floor no picture size changes: the fastest frame of the last 20 s
  floors.push([now, transit]); while (floors.length && now - floors[0][0] > 20000) floors.shift();
  const rtt = Math.min(...floors.map((f) => f[1]));
  const floor = link.low ? LOW_DATA_LEVEL : 0;
  if (transit > TRANSIT_BUDGET_MS && link.level < LEVELS.length - 1) { link.level += 1; upSince = now; recent.length = 0; }
  else if (transit - rtt < (TRANSIT_BUDGET_MS - rtt) / 3 && now - upSince > 3000 && link.level > floor) { link.level -= 1; upSince = now; recent.length = 0; }
  if (link.level < floor) link.level = floor;
}

function frameUrl() {
  const [w, q] = LEVELS[link.level];
  let u = `/stream/camera.jpg?after=${link.seq}&viewer=${viewer}`;
  if (w) u += `&w=${w}`;
  if (q) u += `&q=${q}`;
  return u;
}

let lastUrl = null;
async function pullOne() {
  const t0 = performance.now();
  const r = await fetch(frameUrl(), { cache: "no-store" });
  if (r.status !== 200) throw new Error(`camera ${r.status}`);
  const waited = Number(r.headers.get("X-Wait-Ms") || 0);
  const seq = Number(r.headers.get("X-Frame-Seq") || -1);
  const blob = await r.blob();
  const now = performance.now();
  if (seq <= link.seq) { link.dropped += 1; return; }  // the other request in flight brought a newer one
  link.seq = seq; link.frames += 1; link.bytes += blob.size;
  recent.push([now, blob.size, Math.max(0, now - t0 - waited)]);
  taken.push([now, blob.size]); while (taken.length && now - taken[0][0] > 2000) taken.shift();
  link.shown.push(now); while (link.shown.length && now - link.shown[0] > 2000) link.shown.shift();
  const url = URL.createObjectURL(blob);
  $("camera").src = url;
  if (lastUrl) URL.revokeObjectURL(lastUrl);
  lastUrl = url;
  adapt(now);
}

async function puller(k) {
  for (;;) {
    if (document.hidden || (link.low && k > 0)) { await sleep(500); continue; }  // a hidden tab takes no frames; low data: one request at a time
    const t0 = performance.now();
    try { await pullOne(); } catch (e) { await sleep(1000); }
    if (link.low) await sleep(Math.max(0, LOW_DATA_INTERVAL_MS - (performance.now() - t0)));
  }
}
function sleep(ms) { return new Promise((res) => setTimeout(res, ms)); }

setInterval(() => {  // the figures the camera panel shows
  const now = performance.now();
  const secs = link.shown.length > 1 ? (link.shown[link.shown.length - 1] - link.shown[0]) / 1000 : 0;
  link.fps = secs > 0 ? (link.shown.length - 1) / secs : 0;
  const inWindow = taken.filter((r) => now - r[0] <= 2000).reduce((a, r) => a + r[1], 0);
  link.kBps = inWindow / 2000;
  const el = $("link-stats");
  if (!el) return;
  const [w, q] = LEVELS[link.level];
  el.textContent = full ? "full stream" : `${link.fps.toFixed(1)} fps · ${link.kBps.toFixed(0)} kB/s · ${w || "full"} px · q ${q || "as sent"}`;
}, 1000);

export function initLink() {
  const box = $("low-data");
  if (box) {
    box.checked = link.low;
    box.addEventListener("change", () => {
      link.low = box.checked;
      localStorage.setItem("rownav-low-data", link.low ? "1" : "0");
      if (link.low && link.level < LOW_DATA_LEVEL) link.level = LOW_DATA_LEVEL;
    });
  }
  if (full) {
    $("camera").src = "/stream/camera.mjpg";
    $("camera").addEventListener("error", () => setTimeout(() => { $("camera").src = `/stream/camera.mjpg?t=${Date.now()}`; }, 1000));
    return;
  }
  if (link.low) link.level = LOW_DATA_LEVEL;
  puller(0); puller(1);  // two requests in flight hide the link's round trip
}
