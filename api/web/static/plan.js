// The plan form: the problem to send read from the JSON and the inputs (method, objective, time
// limit, friction, load), sent to /v1/plan, its answer shown and drawn.

import { el, fmt } from "./page.js";
import { api } from "./http.js";
import { clearErrors, setStatus, showAt, showJsonError, showServerError } from "./errors.js";
import { objectDirty, syncObject } from "./object-form.js";
import { showContacts, showDrawing, showSummary } from "./result.js";
import { setupMotion } from "./motion.js";

const LOAD_PARTS = ["fx", "fy", "fz", "mx", "my", "mz"];

// options.load as the load input shows it: "fx, fy, fz, mx, my, mz" ("" without a load or for the zero load)
export function formatLoad(load) {
  if (typeof load !== "object" || load === null) return "";
  const part = (v) => (Array.isArray(v) && v.length === 3 ? v : [0, 0, 0]);
  const values = [...part(load.force), ...part(load.moment)];
  return values.every((v) => v === 0) ? "" : values.map(String).join(", ");
}

// the load input -> {value: {force, moment}} or {error}
function parseLoad(raw) {
  const want = "six comma-separated numbers " + LOAD_PARTS.join(", ");
  const parts = raw.split(",").map((p) => p.trim());
  if (parts.length !== 6) {
    return { error: "expected " + want + "; got " + parts.length + " value" + (parts.length === 1 ? "" : "s") };
  }
  const values = [];
  for (let i = 0; i < 6; i++) {
    const value = Number(parts[i]);
    if (parts[i] === "" || !Number.isFinite(value)) {
      return { error: LOAD_PARTS[i] + (parts[i] === "" ? " is missing" : " is not a number: \u201c" + parts[i] + "\u201d")
        + " (expected " + want + ")" };
    }
    values.push(value);
  }
  return { value: { force: values.slice(0, 3), moment: values.slice(3) } };
}

// the problem to send, or null (the reasons shown next to their fields, nothing sent)
export function problemFromForm() {
  if (objectDirty && !syncObject()) {
    setStatus("Fix the object first", "error");
    return null;
  }
  let problem;
  try {
    problem = JSON.parse(el.json.value);
  } catch (err) {
    showJsonError("(JSON)", "not valid JSON: " + err.message);
    setStatus("Fix the problem JSON first", "error");
    return null;
  }
  if (typeof problem !== "object" || problem === null || Array.isArray(problem)) {
    showJsonError("(JSON)", "the problem must be a JSON object with hand and object");
    setStatus("Fix the problem JSON first", "error");
    return null;
  }
  const options = Object.assign({}, typeof problem.options === "object" && problem.options ? problem.options : {});
  options.method = el.method.value;
  if (el.objective.value) options.objective = el.objective.value;
  const raw = el.timeLimit.value.trim();
  if (raw !== "") {
    const value = Number(raw);
    options.time_limit = Number.isFinite(value) ? value : raw; // the server names what is wrong
  }
  let bad = false;
  const mu = el.friction.value.trim();
  if (el.friction.validity && el.friction.validity.badInput) {
    showAt("friction-error", "friction", "not a number (empty keeps the JSON's friction)");
    bad = true;
  } else if (mu !== "") {
    const value = Number(mu);
    options.friction = Number.isFinite(value) ? value : mu; // a negative or too large mu: the server says so
  }
  const loadText = el.loadInput.value.trim();
  if (loadText !== "") {
    const parsed = parseLoad(loadText);
    if (parsed.error) {
      showAt("load-error", "load", parsed.error);
      bad = true;
    } else {
      options.load = parsed.value;
    }
  }
  if (bad) {
    setStatus("Fix the marked fields first (nothing was sent)", "error");
    return null;
  }
  if (el.approach.checked) options.approach = true;
  problem.options = options;
  return problem;
}

function resetResult() {
  setupMotion(null, null);
  el.summary.hidden = true;
  el.message.hidden = true;
  el.figure.hidden = true;
  el.drawing.replaceChildren();
  el.contacts.innerHTML = "";
}

export async function plan(event) {
  if (event) event.preventDefault();
  clearErrors();
  const problem = problemFromForm();
  if (!problem) return; // the reasons are next to their fields

  resetResult();
  el.plan.disabled = true;
  el.form.setAttribute("aria-busy", "true");
  setStatus("Planning…", "busy");
  try {
    const result = await api("POST", "/v1/plan", problem);
    if (!result.ok) {
      showServerError(result, "", "Plan");
      return;
    }
    const r = result.data;
    showSummary(r);
    const n = r.grasps.length;
    setStatus(r.status + " — " + n + " grasp" + (n === 1 ? "" : "s") + " by " + r.method + " in "
      + fmt(r.wall_time, 3) + " s", r.status);
    showContacts(r.grasps);
    // no grasp at a fixed pose: its near miss is drawn as a free pose of the region it searched
    const miss = !n && r.near_miss && r.near_miss.grasp ? r.near_miss : null;
    const drawnProblem = miss ? Object.assign({}, problem, { object: Object.assign({}, problem.object,
      { free: miss.region }) }) : problem;
    const drawn = await api("POST", "/v1/render", { problem: drawnProblem, grasps: miss ? [miss.grasp] : r.grasps });
    if (!drawn.ok) {
      showServerError(drawn, "problem.", "Drawing");
      return;
    }
    showDrawing(drawn.data, n ? (problem.name || "problem") + ": the planned grasp" + (n > 1 ? "s" : "")
      : miss ? (problem.name || "problem") + ": no grasp at the given pose; its near miss"
        : (problem.name || "problem") + ": no grasp found, the problem alone");
    setupMotion(problem, n ? r.grasps[0] : null);
  } finally {
    el.plan.disabled = false;
    el.form.removeAttribute("aria-busy");
  }
}
