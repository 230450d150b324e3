// rownav field jobs on the dashboard: Start opens a small form (the field, its rows, the first
// turn, the start row, the speed), filled from the saved field and the last job for it; a bad
// value's message stays in the form and nothing starts. The progress readout (rows done of N,
// hectares, time, speed, time left), and "resume at row k" from a stopped run (?resume=ID).
// Plain ES module, no build step.
const $ = (id) => document.getElementById(id);
let ctl = null;  // {post, toast, config}
const LAST_FIELD = "rownav-last-field";

function num(id) {
  const v = $(id).value.trim();
  return v === "" ? null : Number(v);
}

function jobBody() {
  // the keys the operator gave (an empty form is a start as the serve command set it up)
  const body = {};
  const field = $("job-field").value.trim();
  if (field) body.field = field;
  for (const [key, id] of [["rows", "job-rows"], ["start_row", "job-start-row"], ["speed", "job-speed"]]) {
    const v = num(id);
    if (v !== null) body[key] = v;
  }
  const turn = $("job-first-turn").value;
  if (turn && turn !== "auto") body.first_turn = turn;
  if ($("job-resumes").value) body.resumes = $("job-resumes").value;
  return body;
}

function hint() {
  const k = num("job-start-row");
  const inside = k !== null && k > 1;
  $("job-place-hint").hidden = !inside;
  if (inside) $("job-place-row").textContent = String(k);
  $("job-place").hidden = !inside || !(ctl.config().job || {}).can_place;
}

function fill(job) {
  // a saved field's job (or a run's) into the form; what it does not say stays as it is
  if (job.rows != null) $("job-rows").value = job.rows;
  if (job.first_turn) $("job-first-turn").value = job.first_turn;
  if (job.speed != null) $("job-speed").value = job.speed;
  if (job.start_row != null) $("job-start-row").value = job.start_row;
  hint();
}

async function savedField(name) {
  if (!name) return null;
  try {
    const r = await fetch(`/api/fields/${encodeURIComponent(name)}`);
    return r.ok ? await r.json() : null;
  } catch (e) { return null; }
}

async function listFields() {
  try {
    const list = await (await fetch("/api/fields")).json();
    $("job-fields").replaceChildren(...list.map((f) => { const o = document.createElement("option"); o.value = f.name; return o; }));
  } catch (e) { /* the list is a convenience */ }
}

async function onField() {
  const f = await savedField($("job-field").value.trim());
  const known = $("job-known");
  if (!f) { known.textContent = ""; return; }
  fill(f);
  const l = f.learned || {};
  const parts = [];
  if (l.row_length) parts.push(`rows ${l.row_length.toFixed(1)} m long`);
  if (l.row_spacing) parts.push(`${l.row_spacing.toFixed(2)} m apart`);
  if (l.headland) parts.push(`turns ${l.headland.toFixed(1)} m into the headland`);
  known.textContent = parts.length ? `learned on its first pass: ${parts.join(", ")}` : "";
}

export function openForm(prefill = null) {
  const cfg = ctl.config().job || {};
  $("job-error").hidden = true; $("job-error").textContent = "";
  $("job-speed").max = cfg.max_speed ?? "";
  $("job-speed").placeholder = cfg.speed != null ? `${cfg.speed}` : "0.3";
  $("job-speed-limit").textContent = cfg.max_speed != null ? `at most ${cfg.max_speed} m/s` : "";
  $("job-rows").placeholder = cfg.rows != null ? `${cfg.rows}` : "O_F finds the last row";
  $("job-resumes").value = "";
  $("job-start-row").value = "";
  if (prefill) {
    $("job-field").value = prefill.field || "";
    fill(prefill);
    $("job-resumes").value = prefill.resumes || "";
  } else {
    const last = localStorage.getItem(LAST_FIELD) || "";
    $("job-field").value = last;
    if (last) onField();
  }
  $("job-resume-note").hidden = !prefill || !prefill.resumes;
  if (prefill && prefill.resumes) $("job-resume-note").textContent = `resumes run ${prefill.resumes} at row ${prefill.start_row}`;
  listFields();
  hint();
  const d = $("job-dialog");
  if (!d.open) d.showModal();
}

function errorText(data, status) {
  // a 422 names the key: "speed: ..." (FastAPI's detail list), a 409 says why the navigator refused
  if (Array.isArray(data.detail)) {
    return data.detail.map((e) => `${(e.loc || []).filter((x) => x !== "body").join(".") || "job"}: ${e.msg}`).join("; ");
  }
  return data.message || data.detail || `refused (${status})`;
}

async function submit(e) {
  e.preventDefault();
  const body = jobBody();
  const r = await ctl.post("/api/start", body);
  if (!r) return;
  if (!r.ok) {
    $("job-error").textContent = errorText(r.data, r.status);
    $("job-error").hidden = false;
    return;
  }
  if (body.field) localStorage.setItem(LAST_FIELD, body.field);
  $("job-dialog").close();
  ctl.toast(r.data.message || "started");
}

async function place() {
  const k = num("job-start-row");
  if (k === null) return;
  const r = await ctl.post("/api/robot/place", { row: k });
  if (r && !r.ok) { $("job-error").textContent = errorText(r.data, r.status); $("job-error").hidden = false; }
  else if (r) ctl.toast(r.data.message);
}

function clock(s) {
  if (s == null) return "–";
  const m = Math.floor(s / 60), h = Math.floor(m / 60);
  return h ? `${h} h ${String(m % 60).padStart(2, "0")} min` : `${m}:${String(Math.floor(s % 60)).padStart(2, "0")}`;
}

export function progressText(p) {
  if (!p) return "no run yet";
  const rows = p.rows_total != null ? `${p.rows_done}/${p.rows_total}` : `${p.rows_done}`;
  const area = p.area_ha == null ? "– ha" : p.area_ha < 0.01 ? `${Math.round(p.area_ha * 1e4)} m²` : `${p.area_ha.toFixed(2)} ha`;
  const left = p.time_left_s != null ? `~${clock(p.time_left_s)} left` : (p.rows_total != null ? "time left after the first row" : "no row count: no time left");
  return `rows ${rows} · ${area} · ${clock(p.elapsed_s)} · ${p.speed_mps.toFixed(2)} m/s · ${left}`;
}

export function update(s) {
  $("progress").textContent = progressText(s.progress);
  $("progress").title = s.progress && s.progress.last_row_by ? `last row decided by ${s.progress.last_row_by}` : "";
}

export async function resumeFromUrl() {
  const id = new URLSearchParams(location.search).get("resume");
  if (!id) return;
  try {
    const r = await fetch(`/api/runs/${encodeURIComponent(id)}`);
    if (!r.ok) { ctl.toast(`no run ${id} to resume`, true); return; }
    openForm(resumeJob(await r.json()));
  } catch (e) { ctl.toast(`no run ${id} to resume`, true); }
}

export function resumeJob(run) {
  // the stopped run's job, going on at the row after its last one done, with the first turn it used
  const job = run.job || {};
  const done = run.progress ? run.progress.rows_done : (run.rows_done || 0);
  return { field: job.field, rows: job.rows, speed: job.speed, first_turn: run.first_turn || job.first_turn, start_row: done + 1, resumes: run.id };
}

export function initJob(c) {
  ctl = c;
  $("job-form").addEventListener("submit", submit);
  $("job-cancel").addEventListener("click", () => $("job-dialog").close());
  $("job-field").addEventListener("change", onField);
  $("job-start-row").addEventListener("input", hint);
  $("job-place").addEventListener("click", place);
}
