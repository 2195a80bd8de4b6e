// Design: hands scored on a set of targets (a design job), its front, its designs, their grasps.

import { $, appendError, fmt, importSvg, setJobRunning, setStatusOf, short, showJobProgress } from "./page.js";
import { NDJSON, api, pollJob } from "./http.js";
import { clearErrors, detailOf, showAt, showUnauthorised } from "./errors.js";
import { problemFromForm } from "./plan.js";

export const dz = {
  panel: $("design-panel"), form: $("design-form"), json: $("design-json"), run: $("design-run"),
  cancel: $("design-cancel"), fromProblem: $("design-from-problem"), status: $("design-status"),
  progressRow: $("design-progress-row"), progress: $("design-progress"), progressText: $("design-progress-text"),
  error: $("design-error"), figure: $("design-figure"), front: $("design-front"), caption: $("design-caption"),
  table: $("design-table"), evaluations: $("design-evaluations"), evCaption: $("design-evaluations-caption"),
  graspFigure: $("design-grasp-figure"), grasp: $("design-grasp"), graspCaption: $("design-grasp-caption"),
};
const DESIGN_FIXED = ["design", "fingers", "actuators", "coverage", "proven", "epsilon_min", "epsilon_mean",
  "self_intersecting", "pareto", "error"];
let designJob = null;
let designCancelling = false;
let designShown = null; // {spec, base, axes, designs, evaluations} of the last finished design

const setDesignStatus = (text, kind) => setStatusOf(dz.status, text, kind);
const showDesignError = (text, lines) => appendError(dz.error, text, lines);

function showDesignServerError(result, what) {
  if (showUnauthorised(result, what, setDesignStatus, showDesignError)) return;
  const data = result.data || {};
  const errors = Array.isArray(data.errors) ? data.errors : [];
  showDesignError(detailOf(result), errors.map((e) => String(e.field || "body") + ": " + String(e.message || "")));
  setDesignStatus(what + (result.status === 422 ? ": the server rejected the spec" : " failed: HTTP " + result.status),
    "error");
}

function resetDesign() {
  dz.error.replaceChildren();
  dz.error.hidden = true;
  for (const node of [dz.figure, dz.table, dz.evaluations, dz.graspFigure, dz.progressRow]) node.hidden = true;
  dz.front.replaceChildren();
  dz.grasp.replaceChildren();
  designShown = null;
}

const setDesignRunning = (running) => setJobRunning(dz.panel, dz.run, dz.cancel, running);

function showDesignProgress(job) {
  const what = showJobProgress(dz.progress, dz.progressText, dz.progressRow, job, "evaluations");
  if (what) setDesignStatus((designCancelling ? "Cancelling" : what) + " design " + job.id + "…", "busy");
}

// a spec from the problem being edited: its fingers' rho (+-2 %) and K (+-1), its object and,
// for a disc, two of slightly other radii, soft contacts (tolerance 1e-3)
export function designFromProblem() {
  clearErrors([dz.panel]);
  const problem = problemFromForm();
  if (!problem) {
    setDesignStatus("Fix the problem first", "error");
    return;
  }
  delete problem.expected;
  const finger = problem.hand.fingers[0];
  const ks = [finger.phalanges - 1, finger.phalanges, finger.phalanges + 1].filter((k) => k >= 1 && k <= 40);
  const targets = [problem.object];
  if (typeof problem.object.radius === "number") {
    for (const scale of [0.999, 1.001]) targets.push({ ...problem.object, radius: problem.object.radius * scale });
  }
  const spec = {
    problem,
    axes: [{ field: "hand.fingers.*.rho", values: [0.98, 1, 1.02].map((x) => Number(short(finger.rho * x))) }],
    targets,
    options: { tolerance: 1e-3, time_limit: 5 },
  };
  if (!problem.hand.fingers.some((f) => Array.isArray(f.lengths))) {
    spec.axes.push({ field: "hand.fingers.*.phalanges", values: ks });
  }
  dz.json.value = JSON.stringify(spec, null, 1);
  setDesignStatus("A spec from the problem: edit it, then Run design.", "");
}

export async function runDesign(event) {
  if (event) event.preventDefault();
  if (designJob) return;
  clearErrors([dz.panel]);
  resetDesign();
  let spec;
  try {
    spec = JSON.parse(dz.json.value);
  } catch (err) {
    showAt("design-json-error", "design-json", "not valid JSON: " + err.message);
    setDesignStatus("Fix the spec first (nothing was sent)", "error");
    return;
  }
  setDesignRunning(true);
  designCancelling = false;
  setDesignStatus("Submitting the design…", "busy");
  try {
    const submitted = await api("POST", "/v1/jobs", { kind: "design", spec });
    if (!submitted.ok) {
      showDesignServerError(submitted, "Design");
      return;
    }
    designJob = submitted.data;
    const got = await pollJob(designJob, (job) => {
      designJob = job;
      showDesignProgress(job);
    });
    if (got.failed) showDesignServerError(got.failed, "Following design " + got.job.id);
    else await endDesign(got.job, spec);
  } finally {
    designJob = null;
    designCancelling = false;
    setDesignRunning(false);
  }
}

export async function cancelDesign() {
  if (!designJob || designCancelling) return;
  designCancelling = true;
  dz.cancel.disabled = true;
  const result = await api("POST", designJob.links.cancel);
  if (!result.ok && result.status !== 409) {
    designCancelling = false;
    dz.cancel.disabled = false;
    showDesignServerError(result, "Cancel");
  }
}

// a cell of a table row: list and object values arrive as JSON text
const cellValue = (v) => (typeof v === "string" && /^[[{]/.test(v) ? JSON.parse(v) : v);
const lastPart = (field) => field.split(".").pop();

async function endDesign(job, spec) {
  if (job.status !== "done") {
    setDesignStatus("Design " + job.id + " " + job.status, "error");
    if (job.error || job.status !== "cancelled") showDesignError(job.error || "the server gave no reason");
    return;
  }
  setDesignStatus("Design " + job.id + " done; reading its tables…", "busy");
  const [drawn, designs, evaluations] = await Promise.all([
    api("GET", job.links.result, undefined, "image/svg+xml"),
    api("GET", job.links.result + "?limit=100000", undefined, NDJSON),
    api("GET", job.links.result + "?table=evaluations&limit=100000", undefined, NDJSON),
  ]);
  for (const [answer, what] of [[drawn, "The front"], [designs, "The designs"], [evaluations, "The evaluations"]]) {
    if (!answer.ok) {
      showDesignServerError(answer, what);
      return;
    }
  }
  let base = spec.problem;
  if (typeof base === "string") {
    const got = await api("GET", "/v1/problems/" + encodeURIComponent(base));
    base = got.ok ? got.data : null;
  }
  if (base) base = { ...base, options: { ...(base.options || {}), ...(spec.options || {}) } };
  const axes = (spec.axes || []).map((a) => a.field);
  designShown = { spec, base, axes, designs: designs.data, evaluations: evaluations.data };
  const caption = "Coverage against actuators of " + designs.data.length + " designs, coloured by ε₁ min; "
    + "the dashed staircase is the Pareto front (select a point or a row)";
  const node = importSvg(drawn.data, caption);
  if (node) {
    node.removeAttribute("width");
    node.removeAttribute("height");
    for (const dot of node.querySelectorAll("circle.design-point")) {
      dot.style.cursor = "pointer";
      dot.addEventListener("click", () => selectDesign(Number(dot.getAttribute("data-design"))));
    }
    dz.front.replaceChildren(node);
    dz.caption.textContent = caption;
    dz.figure.hidden = false;
  }
  fillDesigns();
  const front = designs.data.filter((d) => d.pareto).length;
  setDesignStatus("Design " + job.id + " done: " + designs.data.length + " designs, " + front + " on the front", "done");
}

function cell(row, text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  row.appendChild(td);
  return td;
}

function headRow(names) {
  const tr = document.createElement("tr");
  for (const name of names) {
    const th = document.createElement("th");
    th.scope = "col";
    th.textContent = name;
    tr.appendChild(th);
  }
  return tr;
}

const pct = (x) => (x == null ? "—" : Math.round(100 * x) + " %");

function fillDesigns() {
  const { axes, designs } = designShown;
  dz.table.tHead.replaceChildren(headRow(["#", ...axes.map(lastPart), "coverage", "proven", "actuators",
    "ε₁ min", "self-intersecting", "front"]));
  const body = dz.table.tBodies[0];
  body.replaceChildren();
  for (const d of designs) {
    const tr = document.createElement("tr");
    tr.dataset.design = String(d.design);
    tr.tabIndex = 0;
    tr.setAttribute("aria-selected", "false");
    if (d.pareto) tr.className = "front";
    cell(tr, String(d.design));
    for (const a of axes) cell(tr, fmt(cellValue(d[a]), 4));
    if (d.error) {
      const td = cell(tr, d.error);
      td.colSpan = 6;
    } else {
      cell(tr, pct(d.coverage), "num");
      cell(tr, pct(d.proven), "num");
      cell(tr, String(d.actuators), "num");
      cell(tr, fmt(d.epsilon_min, 3), "num");
      cell(tr, d.self_intersecting == null ? "—" : fmt(100 * d.self_intersecting, 3) + " %", "num");
    }
    cell(tr, d.pareto ? "✓" : "");
    tr.addEventListener("click", () => selectDesign(d.design));
    tr.addEventListener("keydown", (e) => {
      if (e.key === "Enter" || e.key === " ") {
        e.preventDefault();
        selectDesign(d.design);
      }
    });
    body.appendChild(tr);
  }
  dz.table.hidden = false;
}

function selectDesign(index) {
  if (!designShown) return;
  for (const tr of dz.table.tBodies[0].rows) {
    tr.setAttribute("aria-selected", String(tr.dataset.design === String(index)));
  }
  const d = designShown.designs.find((x) => x.design === index);
  const mine = designShown.evaluations.filter((e) => e.design === index);
  dz.evCaption.textContent = "Design " + index + " (" + designShown.axes.map((a) => lastPart(a) + " = "
    + fmt(cellValue(d[a]), 4)).join(", ") + "): its " + mine.length + " targets";
  const body = dz.evaluations.tBodies[0];
  body.replaceChildren();
  for (const ev of mine) {
    const tr = document.createElement("tr");
    const obj = cellValue(ev.object) || {};
    let what = "#" + ev.target + " " + (obj.shape || "");
    if (typeof obj.radius === "number") what += " r " + fmt(obj.radius, 4);
    if (ev.place === "free") what += " (free)";
    cell(tr, what);
    cell(tr, ev.error ? "error: " + ev.error : ev.status || "—");
    cell(tr, ev.covered ? "yes" : ev.decided ? "no (proven)" : "undecided");
    cell(tr, fmt(ev.epsilon_l1, 3), "num");
    cell(tr, ev.extended_phalanges == null ? "—" : String(ev.extended_phalanges), "num");
    const td = cell(tr, "");
    if (ev.grasp && designShown.base) {
      const button = document.createElement("button");
      button.type = "button";
      button.textContent = "Draw";
      button.setAttribute("aria-label", "Draw design " + index + "'s grasp of target " + ev.target);
      button.addEventListener("click", (e) => {
        e.stopPropagation();
        drawDesignGrasp(ev);
      });
      td.appendChild(button);
    }
    body.appendChild(tr);
  }
  dz.evaluations.hidden = false;
}

// a dotted path set in place (integers index lists, * every element): the planner's rule
function setPath(node, path, value) {
  const parts = path.split(".");
  const walk = (n, i) => {
    if (n === null || typeof n !== "object") return;
    const key = parts[i];
    let keys = [key];
    if (key === "*") keys = Array.isArray(n) ? n.map((_, j) => j) : [];
    else if (Array.isArray(n)) keys = [Number(key) < 0 ? n.length + Number(key) : Number(key)];
    for (const k of keys) {
      if (i === parts.length - 1) n[k] = JSON.parse(JSON.stringify(value));
      else walk(n[k], i + 1);
    }
  };
  walk(node, 0);
}

async function drawDesignGrasp(ev) {
  const problem = JSON.parse(JSON.stringify(designShown.base));
  for (const a of designShown.axes) setPath(problem, a, cellValue(ev[a]));
  const target = cellValue(ev.object);
  if (ev.place === "free") {
    const z = (problem.hand.fingers[0].base || [0, 0, 0])[2] || 0;
    problem.object = { shape: "circle", center: [ev.center_x, ev.center_y], radius: ev.radius, z };
  } else {
    problem.object = { ...target };
    if (problem.object.place === "fixed") delete problem.object.place;
  }
  const grasp = cellValue(ev.grasp);
  for (const f of grasp.fingers) if (f.tangential == null) delete f.tangential;
  const drawn = await api("POST", "/v1/render", { problem, grasps: [grasp] }, "image/svg+xml");
  if (!drawn.ok) {
    showDesignServerError(drawn, "The grasp");
    return;
  }
  const caption = "Design " + ev.design + ", target " + ev.target + ": " + ev.status + ", "
    + ev.extended_phalanges + " extended phalanges, ε₁ " + fmt(ev.epsilon_l1, 3);
  const node = importSvg(drawn.data, caption);
  if (!node) return;
  node.removeAttribute("width");
  node.removeAttribute("height");
  dz.grasp.replaceChildren(node);
  dz.graspCaption.textContent = caption;
  dz.graspFigure.hidden = false;
}
