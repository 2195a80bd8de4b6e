// The bundled problems (GET /v1/problems) and the method and objective choices (GET /v1/methods);
// the first problem is planned as soon as the page opens.

import { el } from "./page.js";
import { api } from "./http.js";
import { clearErrors, setStatus, showAt } from "./errors.js";
import { fillObjectForm } from "./object-form.js";
import { formatLoad, plan } from "./plan.js";
import { setSweepDefaults } from "./sweep.js";

export let listLoaded = false;
let firstShown = false; // the first problem is planned as soon as the page opens
const FIRST_PROBLEM = "primary_2pi3_rho2";

// the method and objective choices come from the server's registry (GET /v1/methods)
async function loadMethods() {
  const result = await api("GET", "/v1/methods");
  if (!result.ok) return;
  const auto = new Option("auto", "auto");
  auto.title = result.data.auto;
  el.method.value = fillChoices(el.method, auto, result.data.methods) || "auto";
  // the objectives too: one list, the registry's
  const byDefault = new Option("default", "");  // left out: nearest with a free centre, else feasible
  byDefault.title = "the problem's own, or its default: nearest with a free centre (object.free), else feasible";
  el.objective.value = fillChoices(el.objective, byDefault, result.data.objectives) || "";
}

// a choice list: ``first``, then the registry's entries (their summary as the tooltip); the choice it held
function fillChoices(select, first, entries) {
  const keep = select.value;
  const option = (e) => Object.assign(new Option(e.name, e.name), { title: e.summary });
  select.replaceChildren(first, ...(entries || []).map(option));
  return keep;
}

export async function loadList() {
  clearErrors([document]);
  loadMethods();
  const result = await api("GET", "/v1/problems");
  if (!result.ok) {
    el.select.innerHTML = "";
    el.select.appendChild(new Option("(not loaded)", ""));
    if (result.status === 401) {
      showAt("token-error", "token", result.data.detail + " — type the token, then press Load");
    } else {
      showAt("problem-select-error", "problem-select", result.data.detail);
    }
    return;
  }
  listLoaded = true;
  const rows = result.data.problems || [];
  el.select.innerHTML = "";
  for (const row of rows) {
    const label = row.expected_status ? row.name + " (" + row.expected_status + ")" : row.name;
    const option = new Option(label, row.name);
    option.title = row.description || "";
    el.select.appendChild(option);
  }
  // open on the simplest problem (the papers' primary circle) and show it planned at once
  const first = rows.find((row) => row.name === FIRST_PROBLEM) || rows[0];
  if (first && (await loadProblem(first.name)) && !firstShown) {
    firstShown = true;
    await plan(null);
  }
}

export async function loadProblem(name) {
  if (!name) return false;
  clearErrors();
  const result = await api("GET", "/v1/problems/" + encodeURIComponent(name));
  if (!result.ok) {
    if (result.status === 401) showAt("token-error", "token", result.data.detail);
    else showAt("problem-select-error", "problem-select", result.data.detail);
    return false;
  }
  const problem = result.data;
  el.select.value = name;
  el.description.textContent = problem.description || "";
  const options = problem.options || {};
  el.method.value = options.method || "auto";
  el.objective.value = options.objective || "feasible";
  el.timeLimit.value = options.time_limit != null ? String(options.time_limit) : "30";
  el.friction.value = typeof options.friction === "number" ? String(options.friction) : "";
  el.loadInput.value = formatLoad(options.load);
  const shown = Object.assign({}, problem);
  delete shown.expected; // the known answer is for tests, not an input
  delete shown.description;
  el.json.value = JSON.stringify(shown, null, 2);
  fillObjectForm(shown.object);
  setSweepDefaults(shown);
  setStatus("Loaded " + name + ". Press Plan.", "");
  return true;
}
