// Sweep: a job planning the problem over a grid of one or two of its fields, its map when done.

import { $, appendError, el, fmt, importSvg, setJobRunning, setStatusOf, short, showJobProgress } from "./page.js";
import { NDJSON, api, pollJob } from "./http.js";
import { clearErrors, detailOf, showAt, showJsonError, showUnauthorised } from "./errors.js";
import { problemFromForm } from "./plan.js";

const SWEEP_AXES = 2;
const LINSPACE = ["start", "stop", "num"]; // linspace.0 .. linspace.2 -> the inputs sweep-start-<i>, ...

const SWEEP_ROWS = 1000; // rows read for the summary (the map has every point)
const SWEEP_STATUSES = ["optimal", "feasible", "infeasible", "timeout", "error"];
let sweepJob = null; // the job being followed (its latest record), null when none runs
let sweepCancelling = false;

const axisInput = (part, i) => $("sweep-" + part + "-" + i);

// the default axes: the object's centre, x then y, each its value +- 2 radii in 11 points
export function setSweepDefaults(problem) {
  const object = problem && typeof problem.object === "object" && problem.object ? problem.object : {};
  // a polygon moves by its offset; the others by their centre
  const moves = Array.isArray(object.vertices) ? "offset" : "center";
  const center = Array.isArray(object[moves]) ? object[moves] : [];
  let radius = typeof object.radius === "number" && object.radius > 0 ? object.radius : 0.5;
  if (Array.isArray(object.semi_axes)) radius = Math.max(...object.semi_axes);
  if (Array.isArray(object.vertices) && object.vertices.length) {
    const n = object.vertices.length;
    const mx = object.vertices.reduce((a, v) => a + v[0], 0) / n;
    const my = object.vertices.reduce((a, v) => a + v[1], 0) / n;
    radius = Math.max(...object.vertices.map((v) => Math.hypot(v[0] - mx, v[1] - my))) || 0.5;
  }
  for (let i = 0; i < SWEEP_AXES; i++) {
    const c = typeof center[i] === "number" ? center[i] : 0;
    axisInput("field", i).value = "object." + moves + "." + i;
    axisInput("start", i).value = short(c - 2 * radius);
    axisInput("stop", i).value = short(c + 2 * radius);
    axisInput("num", i).value = "11";
  }
  el.sweepAxis2.checked = true;
  toggleAxis2();
  suggestFields(problem);
}

// the numeric fields of the problem, offered as axis fields
export function suggestFields(problem) {
  const paths = [];
  const walk = (node, path) => {
    if (paths.length >= 400) return;
    if (typeof node === "number") paths.push(path);
    else if (Array.isArray(node)) node.forEach((v, i) => walk(v, path ? path + "." + i : String(i)));
    else if (node && typeof node === "object") {
      for (const [key, v] of Object.entries(node)) if (key !== "expected") walk(v, path ? path + "." + key : key);
    }
  };
  walk(problem, "");
  el.sweepFields.replaceChildren(...paths.map((path) => new Option(path, path)));
}

export function toggleAxis2() {
  const on = el.sweepAxis2.checked;
  for (const part of ["field", ...LINSPACE]) axisInput(part, 1).disabled = !on;
  $("sweep-axis-1").classList.toggle("off", !on);
}

// a number input's value: the number, or the raw text for the server to name what is wrong
function numberOf(input) {
  const raw = input.value.trim();
  const value = Number(raw);
  return raw !== "" && Number.isFinite(value) ? value : raw;
}

function sweepAxes() {
  const axes = [];
  for (let i = 0; i < (el.sweepAxis2.checked ? 2 : 1); i++) {
    axes.push({ field: axisInput("field", i).value.trim(), linspace: LINSPACE.map((p) => numberOf(axisInput(p, i))) });
  }
  return axes;
}

const setSweepStatus = (text, kind) => setStatusOf(el.sweepStatus, text, kind);
const showSweepError = (text, lines) => appendError(el.sweepError, text, lines);

// a 4xx/5xx answer to a sweep request: each error next to the axis or input it names
function showSweepServerError(result, what) {
  if (showUnauthorised(result, what, setSweepStatus, showSweepError)) return;
  const data = result.data || {};
  const errors = Array.isArray(data.errors) ? data.errors : [];
  if (result.status === 422 && errors.length) {
    for (const e of errors) placeSweepError(String(e.field || "body"), String(e.message || ""));
    setSweepStatus(what + ": the server rejected the sweep (see the marked fields)", "error");
    return;
  }
  showSweepError(detailOf(result));
  setSweepStatus(what + " failed: HTTP " + result.status, "error");
}

function placeSweepError(field, message) {
  if (field === "body") {
    // a rule naming its field in the message: "spec.axes.0.field: ..."
    const named = /^(spec(?:\.\w+)+): ([\s\S]*)$/.exec(message);
    if (named) return placeSweepError(named[1], named[2]);
  }
  const axis = /^spec\.axes\.(\d+)(?:\.(.+))?$/.exec(field);
  if (axis && Number(axis[1]) < SWEEP_AXES) {
    const i = Number(axis[1]);
    const rest = axis[2] || "";
    const part = rest === "field" ? "field" : (/^linspace\.([0-2])$/.exec(rest) || [])[1];
    const input = part === undefined ? null : axisInput(part === "field" ? "field" : LINSPACE[Number(part)], i);
    showAt("sweep-axis-" + i + "-error", input && input.id, input || !rest ? message : rest + ": " + message);
    return;
  }
  if (field === "spec.options.time_limit") {
    showAt("sweep-time-limit-error", "sweep-time-limit", message);
    return;
  }
  if (field.startsWith("spec.problem.")) showJsonError(field.slice("spec.problem.".length), message);
  showSweepError((field === "body" ? "" : field.replace(/^spec\./, "") + ": ") + message);
}

function resetSweep() {
  el.sweepError.replaceChildren();
  el.sweepError.hidden = true;
  el.sweepFigure.hidden = true;
  el.sweepMap.replaceChildren();
  el.sweepCaption.textContent = "";
  el.sweepSummary.hidden = true;
  el.sweepSummary.textContent = "";
  el.sweepProgressRow.hidden = true;
}

const setRunning = (running) => setJobRunning(el.sweepPanel, el.sweepRun, el.sweepCancel, running);

function showProgress(job) {
  const what = showJobProgress(el.sweepProgress, el.sweepProgressText, el.sweepProgressRow, job, "points");
  if (what) setSweepStatus((sweepCancelling ? "Cancelling" : what) + " sweep " + job.id + "…", "busy");
}

export async function runSweep(event) {
  if (event) event.preventDefault();
  if (sweepJob) return; // one at a time (the button is disabled meanwhile)
  clearErrors([el.form, el.sweepPanel]);
  resetSweep();
  const problem = problemFromForm();
  if (!problem) {
    setSweepStatus("Fix the problem first (nothing was sent)", "error");
    return;
  }
  delete problem.expected;
  const options = {};
  if (el.sweepTimeLimit.value.trim() !== "") options.time_limit = numberOf(el.sweepTimeLimit);
  const spec = { problem, axes: sweepAxes(), options };
  setRunning(true);
  sweepCancelling = false;
  setSweepStatus("Submitting the sweep…", "busy");
  try {
    const submitted = await api("POST", "/v1/jobs", { kind: "sweep", spec });
    if (!submitted.ok) {
      showSweepServerError(submitted, "Sweep");
      return;
    }
    sweepJob = submitted.data;
    const job = await followSweep();
    if (job) await endSweep(job, spec);
  } finally {
    sweepJob = null;
    sweepCancelling = false;
    setRunning(false);
  }
}

// the sweep's job until it ends: its last record, or null when it could not be followed
async function followSweep() {
  const got = await pollJob(sweepJob, (job) => {
    sweepJob = job;
    showProgress(job);
  });
  if (got.failed) {
    showSweepServerError(got.failed, "Following sweep " + got.job.id);
    return null;
  }
  return got.job;
}

export async function cancelSweep() {
  if (!sweepJob || sweepCancelling) return;
  sweepCancelling = true;
  el.sweepCancel.disabled = true;
  setSweepStatus("Cancelling sweep " + sweepJob.id + "…", "busy");
  const result = await api("POST", sweepJob.links.cancel);
  if (!result.ok && result.status !== 409) { // 409: it ended meanwhile; the poll shows how
    sweepCancelling = false;
    el.sweepCancel.disabled = false;
    showSweepServerError(result, "Cancel");
  }
}

async function endSweep(job, spec) {
  const p = job.progress || {};
  if (job.status === "cancelled") {
    setSweepStatus("Sweep " + job.id + " cancelled after " + (p.done || 0) + " of " + (p.total || 0) + " "
      + (p.unit || "points") + "; no map", "error");
    if (job.error) showSweepError(job.error);
    return;
  }
  if (job.status !== "done") {
    showSweepError("The sweep " + job.status + ": " + (job.error || "the server gave no reason"));
    setSweepStatus("Sweep " + job.id + " " + job.status, "error");
    return;
  }
  setSweepStatus("Sweep " + job.id + " done; drawing its map…", "busy");
  const [drawn, table] = await Promise.all([
    api("GET", job.links.result, undefined, "image/svg+xml"),
    api("GET", job.links.result + "?limit=" + SWEEP_ROWS, undefined, NDJSON),
  ]);
  if (!drawn.ok) {
    showSweepServerError(drawn, "The map");
    return;
  }
  const rows = table.ok && Array.isArray(table.data) ? table.data : null;
  const names = spec.axes.map((a) => a.field);
  const shape = spec.axes.map((a) => a.linspace[2]).join(" × ");
  const over = names.length > 1 ? names[0] + " (up) × " + names[1] + " (across)" : names[0] + " (across)";
  const caption = "Sweep of " + over + ": " + shape + " points; grasps coloured by ε₁ (yellow: more robust), "
    + "the others by status";
  const node = importSvg(drawn.data, caption);
  if (!node) {
    showSweepError("the map could not be read");
    setSweepStatus("Sweep " + job.id + " done, but its map could not be shown", "error");
    return;
  }
  if (rows) labelCells(node, rows, names);
  el.sweepMap.replaceChildren(node);
  el.sweepCaption.textContent = caption;
  el.sweepFigure.hidden = false;
  const total = Number(job.rows != null ? job.rows : p.total) || 0;
  setSweepStatus("Sweep " + job.id + " done: " + total + " point" + (total === 1 ? "" : "s"), "done");
  if (rows) summariseRows(rows, total);
  else if (!table.ok) showSweepError("the rows could not be read: " + ((table.data || {}).detail || table.status));
}

// a tooltip on every cell of the map: its point's values and outcome
function labelCells(svg, rows, names) {
  const byPoint = new Map(rows.map((r) => [String(r.point), r]));
  for (const cell of svg.querySelectorAll("rect.cell")) {
    const r = byPoint.get(cell.getAttribute("data-point"));
    if (!r) continue;
    const title = document.createElementNS("http://www.w3.org/2000/svg", "title");
    const values = names.map((n) => n + " = " + fmt(r[n], 4)).join(", ");
    let text = values + ": " + (r.status || "error");
    if (r.epsilon_l1 != null) text += ", ε₁ " + fmt(r.epsilon_l1, 4);
    if (r.error) text += " (" + r.error + ")";
    title.textContent = text;
    cell.appendChild(title);
  }
}

// counts per status, and why points could not be planned (the rows' error messages)
function summariseRows(rows, total) {
  const counts = {};
  const reasons = new Map();
  for (const r of rows) {
    const status = r.status || "error";
    counts[status] = (counts[status] || 0) + 1;
    if (r.error) reasons.set(r.error, (reasons.get(r.error) || 0) + 1);
  }
  const parts = SWEEP_STATUSES.concat(Object.keys(counts).filter((k) => !SWEEP_STATUSES.includes(k)))
    .filter((k) => counts[k]).map((k) => counts[k] + " " + k);
  el.sweepSummary.textContent = (rows.length < total ? "First " + rows.length + " of " + total + " points: " : "")
    + parts.join(", ");
  el.sweepSummary.hidden = false;
  if (reasons.size) {
    const failed = [...reasons.values()].reduce((a, b) => a + b, 0);
    const lines = [...reasons].slice(0, 5).map(([message, n]) => message + (n > 1 ? " (" + n + " points)" : ""));
    showSweepError(failed + " of " + rows.length + " points could not be planned:", lines);
    setSweepStatus(el.sweepStatus.textContent + ", " + failed + " not planned", "error");
  }
}

export function sweepDefaultsFromEditor() {
  clearErrors([el.sweepPanel]);
  let problem = null;
  try {
    problem = JSON.parse(el.json.value);
  } catch (err) {
    showSweepError("the problem JSON is not valid JSON (" + err.message + "): the defaults need its object");
    return;
  }
  setSweepDefaults(problem);
}
