// The page: its elements (the sweep's axis fieldsets made first, from their template), and the
// small helpers every panel uses: numbers as text, an SVG answer as a node, a panel's status line
// and error box.

export const $ = (id) => document.getElementById(id);

// the sweep's axis fieldsets, from their template; the second can be switched off
(function makeAxes() {
  const template = $("sweep-axis-template").innerHTML;
  const holder = $("sweep-axes");
  for (let i = 0; i < 2; i += 1) { // SWEEP_AXES of sweep.js
    holder.insertAdjacentHTML("beforeend", template.replaceAll("{i}", String(i)).replaceAll("{n}", String(i + 1)));
  }
  const legend = $("sweep-axis-1").querySelector("legend");
  legend.innerHTML = '<label class="inline"><input type="checkbox" id="sweep-axis-1-on" checked> Axis 2</label>';
})();

export const el = {
  form: $("plan-form"),
  token: $("token"),
  select: $("problem-select"),
  load: $("load-problem"),
  description: $("problem-description"),
  method: $("method"),
  objective: $("objective"),
  timeLimit: $("time-limit"),
  friction: $("friction"),
  loadInput: $("load"),
  json: $("problem-json"),
  plan: $("plan-button"),
  status: $("status"),
  generalError: $("general-error"),
  summary: $("summary"),
  message: $("summary-message"),
  figure: $("drawing-figure"),
  drawing: $("drawing"),
  caption: $("drawing-caption"),
  contacts: $("contacts"),
  approach: $("approach"),
  approachPanel: $("approach-panel"),
  approachBack: $("approach-back"),
  approachPlay: $("approach-play"),
  approachPause: $("approach-pause"),
  approachStep: $("approach-step"),
  approachStatus: $("approach-status"),
  results: $("results-panel"),
  sweepPanel: $("sweep-panel"),
  sweepForm: $("sweep-form"),
  sweepAxis2: $("sweep-axis-1-on"),
  sweepFields: $("sweep-fields"),
  sweepTimeLimit: $("sweep-time-limit"),
  sweepRun: $("sweep-run"),
  sweepCancel: $("sweep-cancel"),
  sweepDefaults: $("sweep-defaults"),
  sweepStatus: $("sweep-status"),
  sweepProgressRow: $("sweep-progress-row"),
  sweepProgress: $("sweep-progress"),
  sweepProgressText: $("sweep-progress-text"),
  sweepError: $("sweep-error"),
  sweepFigure: $("sweep-figure"),
  sweepMap: $("sweep-map"),
  sweepCaption: $("sweep-caption"),
  sweepSummary: $("sweep-summary"),
};

export const short = (x) => String(Number(x.toPrecision(6)));

export function fmt(x, digits) {
  if (x === null || x === undefined) return "—";
  if (typeof x !== "number") return String(x);
  if (x === 0) return "0";
  const a = Math.abs(x);
  if (a < 1e-3 || a >= 1e5) return x.toExponential((digits || 4) - 1);
  return String(Number(x.toPrecision(digits || 4)));
}

export function fmtVector(v) {
  return "(" + v.map((x) => fmt(Math.abs(x) < 1e-12 ? 0 : x, 4)).join(", ") + ")";
}

// an SVG document from the server as a node of this page, or null when it is not one
export function importSvg(svgText, caption) {
  const doc = new DOMParser().parseFromString(String(svgText), "image/svg+xml");
  const svg = doc.documentElement;
  if (!svg || svg.nodeName !== "svg" || doc.getElementsByTagName("parsererror").length) return null;
  const node = document.importNode(svg, true);
  node.setAttribute("role", "img");
  node.setAttribute("aria-label", caption);
  return node;
}

// a job's panel while its job runs: the run button off, the cancel button shown, the panel busy
export function setJobRunning(panel, run, cancel, running) {
  run.disabled = running;
  cancel.hidden = !running;
  cancel.disabled = !running;
  if (running) panel.setAttribute("aria-busy", "true");
  else panel.removeAttribute("aria-busy");
}

// a job's progress on its bar ("done / total unit"); its state's word while queued or running, else null
export function showJobProgress(bar, text, row, job, unit) {
  const p = job.progress || {};
  const total = Number(p.total) || 0;
  const done = Number(p.done) || 0;
  bar.max = Math.max(total, 1);
  bar.value = Math.min(done, Math.max(total, 1));
  text.textContent = done + " / " + total + " " + (p.unit || unit);
  row.hidden = false;
  row.dataset.status = job.status;
  return { queued: "Queued", running: "Running" }[job.status] || null;
}

// a panel's status line, and its error box: a message and, below it, a list of lines
export function setStatusOf(node, text, kind) {
  node.textContent = text;
  node.dataset.kind = kind || "";
}

export function appendError(box, text, lines) {
  const node = document.createElement("p");
  node.textContent = text;
  box.appendChild(node);
  if (lines && lines.length) {
    const list = document.createElement("ul");
    for (const line of lines) {
      const item = document.createElement("li");
      item.textContent = line;
      list.appendChild(item);
    }
    box.appendChild(list);
  }
  box.hidden = false;
}
