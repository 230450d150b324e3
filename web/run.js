// rownav run review: one past run from /api/runs/{id}: its outcome, figures, interventions,
// trajectory over the field, plotted errors and event timeline. Plain ES module, no build step.
import { drawTramlines } from "/web/fieldmap.js";
const $ = (id) => document.getElementById(id);
const runId = decodeURIComponent(location.pathname.split("/").filter(Boolean).pop() || "");
const view = { run: null, cursor: null };

function text(el, v) { el.textContent = v === null || v === undefined || v === "" ? "–" : String(v); return el; }
function cell(tr, v) { tr.appendChild(text(document.createElement("td"), v)); }

function figures(r) {
  const rows = [
    ["field", r.field], ["robot", r.robot], ["seed", r.seed], ["started", r.start], ["duration", r.duration_s != null ? `${(r.duration_s / 60).toFixed(1)} min` : null],
    ["coverage", r.coverage_pct != null ? `${Number(r.coverage_pct).toFixed(1)} %` : null],
    ["rows", r.rows_traversed != null ? `${r.rows_traversed} / ${r.rows_total}` : r.rows_done],
    ["switches", r.switches],
    ["cross-track (median)", r.xte_median_cm != null ? `${r.xte_median_cm} cm` : null],
    ["heading (median)", r.heading_median_deg != null ? `${r.heading_median_deg}°` : null],
    ["crop damage", r.crop_damage != null ? `${r.crop_damage} plants` : null],
    ["command latency", r.latency_median_ms != null ? `${r.latency_median_ms} ms median, ${r.latency_p95_ms} ms p95` : null],
    ["interventions", (r.interventions || []).length],
    ["alerts", (r.alerts || []).length],
  ];
  const tb = $("figures").querySelector("tbody"); tb.replaceChildren();
  for (const [k, v] of rows) { const tr = document.createElement("tr"); const th = document.createElement("th"); th.textContent = k; tr.appendChild(th); cell(tr, v); tb.appendChild(tr); }
}

function runLink(id) {
  const a = document.createElement("a"); a.href = `/runs/${encodeURIComponent(id)}`; a.textContent = id; return a;
}

function fieldJob(r) {
  // the job the run was started with, its progress, the runs it is linked to and their coverage together
  const job = r.job || {}, p = r.progress || {};
  const clock = (s) => (s == null ? null : `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`);
  const rows = [
    ["saved field", job.field], ["job", Object.keys(job).length ? JSON.stringify(job) : "none (the serve command's defaults)"],
    ["rows done", p.rows_done != null ? (p.rows_total != null ? `${p.rows_done} of ${p.rows_total}` : `${p.rows_done}`) : null],
    ["area", p.area_ha != null ? `${p.area_ha.toFixed(3)} ha` : null], ["elapsed", clock(p.elapsed_s)],
    ["speed (mean)", p.speed_mps != null ? `${p.speed_mps.toFixed(2)} m/s` : null],
    ["first turn", r.first_turn ? `${r.first_turn}${p.first_turn_by ? ` (${p.first_turn_by})` : ""}` : null],
    ["last row by", p.last_row_by],
    ["combined coverage", r.combined ? `${r.combined.coverage_pct} % (${r.combined.rows_traversed} / ${r.combined.rows_total} rows, runs ${r.combined.runs.join(", ")})` : null],
  ];
  const tb = $("field-job").querySelector("tbody"); tb.replaceChildren();
  for (const [k, v] of rows) { const tr = document.createElement("tr"); const th = document.createElement("th"); th.textContent = k; tr.appendChild(th); cell(tr, v); tb.appendChild(tr); }
  for (const [k, id] of [["resumes run", r.resumes], ["resumed by run", r.resumed_by]]) {
    if (!id) continue;
    const tr = document.createElement("tr"); const th = document.createElement("th"); th.textContent = k;
    const td = document.createElement("td"); td.appendChild(runLink(id)); tr.append(th, td); tb.appendChild(tr);
  }
  const link = $("resume-link");
  link.hidden = r.resume_at == null || !!r.resumed_by;
  if (r.resume_at != null) { link.textContent = `resume at row ${r.resume_at}`; link.href = `/?resume=${encodeURIComponent(r.id)}`; }
}

function interventions(r) {
  const tb = $("interventions").querySelector("tbody"); tb.replaceChildren();
  for (const i of r.interventions || []) {
    const tr = document.createElement("tr"); tr.className = "seek";
    for (const v of [i.t != null ? i.t.toFixed(1) : null, i.kind.replace("_", " "), i.by, i.wall]) cell(tr, v);
    tr.addEventListener("click", () => seek(i.t));
    tb.appendChild(tr);
  }
  if (!(r.interventions || []).length) { const tr = document.createElement("tr"); cell(tr, "none"); tb.appendChild(tr); }
  const ul = $("warnings"); ul.replaceChildren();
  for (const w of r.warnings || []) { const li = document.createElement("li"); li.className = "seek"; li.textContent = `${w.t.toFixed(1)} s · ${w.warning}`; li.addEventListener("click", () => seek(w.t)); ul.appendChild(li); }
  if (!(r.warnings || []).length) ul.appendChild(text(document.createElement("li"), "none"));
}

function alerts(r) {
  // every alert of the run with its frame, what became of it, and links to its moment
  const ul = $("alerts"); ul.replaceChildren();
  for (const a of r.alerts || []) {
    const li = document.createElement("li"); li.className = `alert-item seek sev-${a.severity}`; li.dataset.id = String(a.id);
    if (a.thumbnail) {
      const img = document.createElement("img"); img.alt = `camera at alert ${a.id}`; img.loading = "lazy";
      img.src = `/api/runs/${encodeURIComponent(r.id)}/alerts/${a.id}.jpg`; li.appendChild(img);
    }
    const body = document.createElement("div");
    const head = document.createElement("b"); head.textContent = `${a.t.toFixed(1)} s · ${a.severity.replace("_", " ")} · ${a.kind.replace("_", " ")}`;
    const cause = document.createElement("div"); cause.textContent = a.cause;
    const end = document.createElement("div"); end.className = "muted";
    end.textContent = `row ${a.row}${a.fsm_state ? `, switch ${a.fsm_state}` : ""} · ${a.resolution ? a.resolution.replace("_", " ") : "open"}${a.resolved_t != null ? ` at ${a.resolved_t.toFixed(1)} s` : ""}`;
    body.append(head, cause, end);
    if (view.rerunBase && r.rrd) {
      const link = document.createElement("a"); link.className = "seek-rerun"; link.target = "_blank"; link.rel = "noopener";
      link.href = `${view.rerunBase}?url=${encodeURIComponent(`${location.origin}${r.rrd}#when=sim_time@${a.t.toFixed(2)}s`)}`;
      link.textContent = "seek in rerun"; link.addEventListener("click", (e) => e.stopPropagation());
      body.appendChild(link);
    }
    li.appendChild(body);
    li.addEventListener("click", () => seek(a.t));
    ul.appendChild(li);
  }
  if (!(r.alerts || []).length) ul.appendChild(text(document.createElement("li"), "none"));
}

function events(r) {
  const ol = $("events"); ol.replaceChildren();
  for (const e of r.events || []) {
    const li = document.createElement("li"); li.className = `seek mode-${e.mode}-text`;
    const t = document.createElement("b"); t.textContent = `${e.t.toFixed(1)} s`;
    li.append(t, ` ${e.event}`);
    li.addEventListener("click", () => seek(e.t));
    ol.appendChild(li);
  }
  if (!(r.events || []).length) ol.appendChild(text(document.createElement("li"), "no events recorded (a run from before events were kept)"));
}

function seek(t) {
  if (t == null) return;
  view.cursor = t;
  const rv = view.run.review;
  let where = "";
  if (rv && rv.track_t && rv.track_t.length) {
    const i = nearest(rv.track_t, t); const p = rv.track[i];
    where = ` · robot at (${p[0].toFixed(2)}, ${p[1].toFixed(2)}) m`;
  }
  $("cursor-info").textContent = `t = ${t.toFixed(1)} s${where}`;
  drawMap(); drawPlots();
}

function nearest(ts, t) { let lo = 0, hi = ts.length - 1; while (lo < hi) { const m = (lo + hi) >> 1; if (ts[m] < t) lo = m + 1; else hi = m; } return lo; }

function drawMap() {
  const c = $("map"), g = c.getContext("2d"), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const rv = view.run.review; if (!rv || !rv.track) { g.fillStyle = "#777"; g.fillText("no track recorded for this run", 12, 20); return; }
  const f = rv.field, pts = rv.track;
  let xs, ys;
  if (f) { xs = [-f.headland, f.row_length + f.headland]; const ry = f.rows.flat().map((p) => p[1]); ys = [Math.min(...ry) - f.verge - f.row_spacing, Math.max(...ry) + f.verge + f.row_spacing]; }
  else { const px = pts.map((p) => p[0]), py = pts.map((p) => p[1]); xs = [Math.min(...px, 0) - 1, Math.max(...px, 0) + 1]; ys = [Math.min(...py, 0) - 1, Math.max(...py, 0) + 1]; }
  const sc = Math.min((W - 20) / (xs[1] - xs[0]), (H - 20) / (ys[1] - ys[0]));
  const X = (x) => 10 + (x - xs[0]) * sc, Y = (y) => H - 10 - (y - ys[0]) * sc;
  if (f) {
    g.fillStyle = "#efe9dc"; g.fillRect(X(xs[0]), Y(ys[1]), (xs[1] - xs[0]) * sc, (ys[1] - ys[0]) * sc);
    drawTramlines(g, f, X, Y);
    f.rows.forEach((r, i) => {
      const done = rv.rows_done && rv.rows_done[i];
      g.strokeStyle = done ? "#2e8b57" : "#a9c9a9"; g.lineWidth = done ? 3 : 1.5;
      g.beginPath(); g.moveTo(X(r[0][0]), Y(r[0][1])); g.lineTo(X(r[1][0]), Y(r[1][1])); g.stroke();
    });
  }
  g.strokeStyle = "#d62728"; g.lineWidth = 1.5; g.beginPath();
  pts.forEach((p, i) => (i ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))));
  g.stroke();
  if (view.cursor != null && rv.track_t && rv.track_t.length) {
    const p = pts[nearest(rv.track_t, view.cursor)];
    g.fillStyle = "#2d6cdf"; g.beginPath(); g.arc(X(p[0]), Y(p[1]), 6, 0, 2 * Math.PI); g.fill();
  }
  g.fillStyle = "#555"; g.font = "11px system-ui";
  const done = rv.rows_done ? rv.rows_done.filter(Boolean).length : null;
  g.fillText(f ? `${done ?? "–"}/${f.rows.length} rows done · ${f.name}` : "track only (no field map)", 12, 16);
}

function drawPlots() {
  const c = $("plots"), g = c.getContext("2d"), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const rv = view.run.review; if (!rv || !rv.series || !rv.series.t.length) { g.fillStyle = "#777"; g.fillText("no errors recorded for this run", 12, 20); return; }
  const t = rv.series.t, t0 = t[0], t1 = t[t.length - 1] || t0 + 1;
  const lanes = [["dtheta_deg", "Δθ (°)", "#d62728"], ["dl_px", "ΔL (px)", "#2d6cdf"], ["w", "ω (rad/s)", "#2e8b57"]];
  const lh = H / lanes.length, X = (v) => 40 + (v - t0) / (t1 - t0 || 1) * (W - 50);
  lanes.forEach(([key, label, colour], k) => {
    const ys = rv.series[key], finite = ys.filter((v) => v !== null);
    const top = k * lh + 6, h = lh - 16;
    const m = Math.max(1e-6, ...finite.map(Math.abs));
    const Y = (v) => top + h / 2 - (v / m) * (h / 2);
    g.strokeStyle = "#ddd"; g.beginPath(); g.moveTo(40, Y(0)); g.lineTo(W - 10, Y(0)); g.stroke();
    g.strokeStyle = colour; g.lineWidth = 1; g.beginPath(); let pen = false;
    ys.forEach((v, i) => { if (v === null) { pen = false; return; } if (pen) g.lineTo(X(t[i]), Y(v)); else { g.moveTo(X(t[i]), Y(v)); pen = true; } });
    g.stroke();
    g.fillStyle = "#444"; g.font = "11px system-ui"; g.fillText(label, 2, top + 10); g.fillText(`±${m.toFixed(2)}`, 2, top + 24);
  });
  if (view.cursor != null) { g.strokeStyle = "#2d6cdf"; g.beginPath(); g.moveTo(X(view.cursor), 0); g.lineTo(X(view.cursor), H); g.stroke(); }
  g.fillStyle = "#444"; g.fillText(`${t0.toFixed(0)} s`, 40, H - 2); g.fillText(`${t1.toFixed(0)} s`, W - 50, H - 2);
}

async function remove() {
  const tok = sessionStorage.getItem("rownav-token") || "";
  if (!tok) { $("message").textContent = "deleting needs the operator's token: enter it on the dashboard first"; return; }
  if (!confirm(`Delete run ${runId} and its recording? This cannot be undone.`)) return;
  const r = await fetch(`/api/runs/${encodeURIComponent(runId)}`, { method: "DELETE", headers: { Authorization: `Bearer ${tok}` } });
  if (r.ok) { location.href = "/"; return; }
  const body = await r.json().catch(() => ({}));
  $("message").textContent = `not deleted: ${body.detail || r.status}`;
}

async function boot() {
  $("delete-run").addEventListener("click", remove);
  const r = await fetch(`/api/runs/${encodeURIComponent(runId)}`);
  if (!r.ok) { $("message").textContent = `no such run: ${runId}`; text($("run-id"), runId); return; }
  const run = view.run = await r.json();
  text($("run-id"), run.id);
  text($("outcome"), run.outcome); $("outcome").className = `badge mode-${run.outcome === "stopped" ? "idle" : run.outcome}`;
  text($("cause"), run.cause || "");
  if (run.rrd) {
    $("rrd-download").href = run.rrd; $("rrd-download").hidden = false;
    try {
      const cfg = await (await fetch("/api/config")).json();
      if (cfg.rerun_viewer_url) {
        view.rerunBase = cfg.rerun_viewer_url;
        $("rerun-open").href = `${cfg.rerun_viewer_url}?url=${encodeURIComponent(location.origin + run.rrd)}`;
        $("rerun-open").hidden = false;
      }
    } catch (e) { /* the viewer link is optional */ }
  }
  figures(run); fieldJob(run); interventions(run); alerts(run); events(run); drawMap(); drawPlots();
  document.body.dataset.ready = "1";
}
boot();
