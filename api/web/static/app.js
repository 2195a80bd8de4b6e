// grasp-planner viewer: plain script, no build step. Talks to the API of the server that serves it.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);

  // the sweep's axis fieldsets, from their template; the second can be switched off
  (function makeAxes() {
    const template = $("sweep-axis-template").innerHTML;
    const holder = $("sweep-axes");
    for (let i = 0; i < 2; i += 1) { // SWEEP_AXES
      holder.insertAdjacentHTML("beforeend", template.replaceAll("{i}", String(i)).replaceAll("{n}", String(i + 1)));
    }
    const legend = $("sweep-axis-1").querySelector("legend");
    legend.innerHTML = '<label class="inline"><input type="checkbox" id="sweep-axis-1-on" checked> Axis 2</label>';
  })();

  // inputs holding a field of the problem: the server's error field -> the element showing it
  const FIELD_INPUTS = {
    "options.method": "method",
    "options.objective": "objective",
    "options.time_limit": "time-limit",
    "options.friction": "friction",
    "options.load": "load", // and its parts: options.load.force.2 -> "force.2: ..." under the load input
    "object.shape": "object-shape",
    "object.center": "object-center",
    "object.radius": "object-radius",
    "object.semi_axes": "object-semi-axes",
    "object.vertices": "object-vertices",
    "object.offset": "object-offset",
    "object.angle": "object-angle",
    "object.z_min": "object-heights",
    "object.z_max": "object-heights",
    "object.z": "object-z",
    "object.free": "object-free",
    "object.free.center": "object-free",
  };
  const LOAD_PARTS = ["fx", "fy", "fz", "mx", "my", "mz"];

  const el = {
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

  let listLoaded = false;
  let firstShown = false; // the first problem is planned as soon as the page opens
  const FIRST_PROBLEM = "primary_2pi3_rho2";
  const NDJSON = "application/x-ndjson";

  // ------------------------------------------------------------------------------------------
  // HTTP
  // ------------------------------------------------------------------------------------------

  // accept: the Accept header (default: JSON or SVG); a JSON-lines answer comes back as a list of rows
  async function api(method, path, body, accept) {
    const headers = { Accept: accept || "application/json, image/svg+xml" };
    const token = el.token.value.trim();
    if (token) headers.Authorization = "Bearer " + token;
    // every POST is JSON, also an empty one (the server refuses others: no cross-site form posts)
    if (body !== undefined || method === "POST") headers["Content-Type"] = "application/json";
    let response;
    try {
      response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    } catch (err) {
      return { ok: false, status: 0, data: { detail: "the server did not answer (" + err.message + ")", errors: [] } };
    }
    const type = response.headers.get("Content-Type") || "";
    let data;
    if (type.includes(NDJSON)) {
      try {
        data = (await response.text()).split("\n").filter((line) => line.trim()).map((line) => JSON.parse(line));
      } catch (err) {
        data = { detail: "unreadable answer: " + err.message, errors: [] };
      }
    } else if (type.includes("json")) {
      try {
        data = await response.json();
      } catch (err) {
        data = { detail: "unreadable answer: " + err.message, errors: [] };
      }
    } else {
      data = await response.text();
    }
    if (!response.ok && (typeof data !== "object" || data === null)) {
      data = { detail: "HTTP " + response.status + ": " + String(data).slice(0, 300), errors: [] };
    }
    return { ok: response.ok, status: response.status, data };
  }

  // ------------------------------------------------------------------------------------------
  // errors next to their fields
  // ------------------------------------------------------------------------------------------

  // the errors shown in some parts of the page (default: the problem form and the plan result)
  function clearErrors(parts) {
    for (const part of parts || [el.form, el.results]) {
      part.querySelectorAll(".error").forEach((node) => {
        node.hidden = true;
        node.textContent = "";
      });
      part.querySelectorAll("[aria-invalid]").forEach((node) => node.removeAttribute("aria-invalid"));
    }
  }

  function showAt(errorId, inputId, text) {
    const node = $(errorId);
    const line = document.createElement("span");
    line.className = "error-line";
    line.textContent = text;
    if (node.childNodes.length) node.appendChild(document.createElement("br"));
    node.appendChild(line);
    node.hidden = false;
    if (inputId) $(inputId).setAttribute("aria-invalid", "true");
  }

  function showJsonError(field, message) {
    const node = $("problem-json-error");
    let list = node.querySelector("ul");
    if (!list) {
      list = document.createElement("ul");
      node.appendChild(list);
    }
    const item = document.createElement("li");
    const code = document.createElement("code");
    code.className = "field-path";
    code.textContent = field;
    item.appendChild(code);
    item.appendChild(document.createTextNode(": " + message));
    item.dataset.field = field;
    list.appendChild(item);
    node.hidden = false;
    el.json.setAttribute("aria-invalid", "true");
  }

  function showGeneral(text) {
    el.generalError.textContent = text;
    el.generalError.hidden = false;
  }

  // a 4xx/5xx answer; prefix: the path of the problem in the request body ("" for /v1/plan)
  function showServerError(result, prefix, what) {
    const data = result.data || {};
    const detail = typeof data.detail === "string" ? data.detail : "HTTP " + result.status;
    if (result.status === 401) {
      showAt("token-error", "token", detail);
      setStatus(what + ": not authorised — type the server's token above", "error");
      return;
    }
    const errors = Array.isArray(data.errors) ? data.errors : [];
    if (result.status === 422 && errors.length) {
      for (const e of errors) {
        let field = String(e.field || "body");
        let message = String(e.message || "");
        if (prefix && field.startsWith(prefix)) field = field.slice(prefix.length);
        else if (prefix && field !== "body") {
          showGeneral(field + ": " + message); // e.g. grasps.0.fingers of a render request
          continue;
        }
        if (field === "body") {
          // a whole-problem check names its field in the message: "options.load.force.2: a circle is planar ..."
          const named = /^([A-Za-z_]\w*(?:\.\w+)+): ([\s\S]*)$/.exec(message);
          const path = named && prefix && named[1].startsWith(prefix) ? named[1].slice(prefix.length) : named && named[1];
          if (path && inputFor(path)) {
            field = path;
            message = named[2];
          }
        }
        const target = inputFor(field);
        if (target) showAt(target.input + "-error", target.input, target.rest ? target.rest + ": " + message : message);
        else showJsonError(field === "body" ? "(JSON)" : field, message);
      }
      setStatus(what + ": the server rejected the input (see the marked fields)", "error");
      return;
    }
    showGeneral(detail);
    setStatus(what + " failed: HTTP " + result.status, "error");
  }

  // the form input showing a field or one of its parts: {input, rest} ("options.load.force.2" -> load, "force.2")
  function inputFor(field) {
    for (const [key, input] of Object.entries(FIELD_INPUTS)) {
      if (field === key) return { input, rest: "" };
      if (field.startsWith(key + ".")) return { input, rest: field.slice(key.length + 1) };
    }
    return null;
  }

  function setStatus(text, kind) {
    el.status.textContent = text;
    el.status.dataset.kind = kind || "";
  }

  // ------------------------------------------------------------------------------------------
  // bundled problems
  // ------------------------------------------------------------------------------------------

  // the method and objective choices come from the server's registry (GET /v1/methods)
  async function loadMethods() {
    const result = await api("GET", "/v1/methods");
    if (!result.ok) return;
    const keep = el.method.value;
    el.method.innerHTML = "";
    const auto = new Option("auto", "auto");
    auto.title = result.data.auto;
    el.method.appendChild(auto);
    for (const m of result.data.methods || []) {
      const option = new Option(m.name, m.name);
      option.title = m.summary;
      el.method.appendChild(option);
    }
    el.method.value = keep || "auto";
    // the objectives too: one list, the registry's
    const keepObjective = el.objective.value;
    el.objective.innerHTML = "";
    const byDefault = new Option("default", "");  // left out: nearest with a free centre, else feasible
    byDefault.title = "the problem's own, or its default: nearest with a free centre (object.free), else feasible";
    el.objective.appendChild(byDefault);
    for (const o of result.data.objectives || []) {
      const option = new Option(o.name, o.name);
      option.title = o.summary;
      el.objective.appendChild(option);
    }
    el.objective.value = keepObjective || "";
  }

  async function loadList() {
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

  async function loadProblem(name) {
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

  // ------------------------------------------------------------------------------------------
  // the object editor: a form over the JSON's "object" (docs/contract.md, convex objects)
  // ------------------------------------------------------------------------------------------

  const OBJECT_INPUTS = ["object-shape", "object-center", "object-radius", "object-semi-axes", "object-vertices",
    "object-offset", "object-angle", "object-z", "object-heights", "object-free"];
  let objectDirty = false;

  function showShapeFields(shape) {
    document.querySelectorAll("#object-fieldset [data-shapes]").forEach((node) => {
      node.hidden = !node.dataset.shapes.split(" ").includes(shape);
    });
  }

  const joined = (v) => (Array.isArray(v) ? v.map(String).join(", ") : "");

  function fillObjectForm(obj) {
    if (typeof obj !== "object" || obj === null) return;
    const shape = typeof obj.shape === "string" ? obj.shape : "circle";
    $("object-shape").value = shape;
    showShapeFields(shape);
    $("object-center").value = joined(obj.center);
    $("object-radius").value = typeof obj.radius === "number" ? String(obj.radius) : "";
    $("object-semi-axes").value = joined(obj.semi_axes);
    $("object-vertices").value = Array.isArray(obj.vertices) ? obj.vertices.map(joined).join("\n") : "";
    $("object-offset").value = joined(Array.isArray(obj.offset) ? obj.offset : [0, 0]);
    $("object-angle").value = String(typeof obj.angle === "number" ? obj.angle : 0);
    $("object-z").value = String(typeof obj.z === "number" ? obj.z : 0);
    $("object-heights").value = typeof obj.z_min === "number" ? obj.z_min + ", " + obj.z_max : "0, 1";
    const free = obj.free && typeof obj.free === "object" ? obj.free.center : undefined;
    $("object-free").value = typeof free === "number" ? String(free) : Array.isArray(free) ? joined(free) : "";
    objectDirty = false;
  }

  // "a, b" -> [a, b] (count numbers) or {error}
  function numbersOf(raw, count, names) {
    const parts = raw.split(",").map((p) => p.trim());
    if (parts.length !== count) return { error: "expected " + names + " (" + count + " comma-separated numbers)" };
    const values = parts.map(Number);
    const bad = parts.findIndex((p, i) => p === "" || !Number.isFinite(values[i]));
    if (bad >= 0) return { error: "\u201c" + parts[bad] + "\u201d is not a number (expected " + names + ")" };
    return { value: values };
  }

  // the object the form describes: {value} or {errors: [[input id, message], ...]}
  function objectFromForm() {
    const shape = $("object-shape").value;
    const out = { shape };
    const errors = [];
    const take = (id, count, names, key, single) => {
      const got = numbersOf($(id).value, count, names);
      if (got.error) errors.push([id, got.error]);
      else if (single) out[key] = got.value[0];
      else out[key] = got.value;
      return got;
    };
    const extruded = ["cylinder", "elliptic_cylinder", "prism"].includes(shape);
    if (["circle", "cylinder", "ellipse", "elliptic_cylinder"].includes(shape)) take("object-center", 2, "x, y", "center");
    if (shape === "circle" || shape === "cylinder") take("object-radius", 1, "the radius", "radius", true);
    if (shape === "ellipse" || shape === "elliptic_cylinder") take("object-semi-axes", 2, "a, b", "semi_axes");
    if (shape === "polygon" || shape === "prism") {
      const lines = $("object-vertices").value.split("\n").map((l) => l.trim()).filter((l) => l !== "");
      const vertices = [];
      lines.forEach((line, i) => {
        const got = numbersOf(line, 2, "x, y");
        if (got.error) errors.push(["object-vertices", "line " + (i + 1) + ": " + got.error]);
        else vertices.push(got.value);
      });
      out.vertices = vertices;
      take("object-offset", 2, "dx, dy", "offset");
    }
    if (shape !== "circle" && shape !== "cylinder") take("object-angle", 1, "the angle in radians", "angle", true);
    if (extruded) {
      const got = numbersOf($("object-heights").value, 2, "z_min, z_max");
      if (got.error) errors.push(["object-heights", got.error]);
      else [out.z_min, out.z_max] = got.value;
    } else {
      take("object-z", 1, "the plane's z", "z", true);
    }
    const free = $("object-free").value.trim();
    if (free !== "") {  // object.free.center: one half-width, or "wx, wy"
      const got = numbersOf(free, free.includes(",") ? 2 : 1, free.includes(",") ? "wx, wy" : "a half-width");
      if (got.error) errors.push(["object-free", got.error]);
      else out.free = { center: got.value.length === 1 ? got.value[0] : got.value };
    }
    return errors.length ? { errors } : { value: out };
  }

  function clearObjectErrors() {
    for (const id of OBJECT_INPUTS) {
      const node = $(id + "-error");
      node.hidden = true;
      node.textContent = "";
      $(id).removeAttribute("aria-invalid");
    }
  }

  // the form -> the JSON's object; false (the reasons shown next to their inputs) when it does not parse
  function syncObject() {
    clearObjectErrors();
    const got = objectFromForm();
    if (got.errors) {
      for (const [id, message] of got.errors) showAt(id + "-error", id, message);
      return false;
    }
    let problem;
    try {
      problem = JSON.parse(el.json.value);
    } catch (err) {
      return true; // the JSON itself is broken: planning says so next to it
    }
    if (typeof problem !== "object" || problem === null) return true;
    problem.object = got.value;
    el.json.value = JSON.stringify(problem, null, 2);
    objectDirty = false;
    return true;
  }

  // a new shape keeps the object's place and size: a circle's radius, the larger semi-axis, the
  // polygon's largest distance from its vertices' mean
  function changeShape() {
    let old = {};
    try {
      old = JSON.parse(el.json.value).object || {};
    } catch (err) {
      old = {};
    }
    let c = Array.isArray(old.center) ? old.center : [0, 0];
    let size = typeof old.radius === "number" ? old.radius : 0.5;
    if (Array.isArray(old.semi_axes)) size = Math.max(...old.semi_axes);
    if (Array.isArray(old.vertices) && old.vertices.length) {
      const n = old.vertices.length;
      const off = Array.isArray(old.offset) ? old.offset : [0, 0];
      c = [old.vertices.reduce((a, v) => a + v[0], 0) / n + off[0], old.vertices.reduce((a, v) => a + v[1], 0) / n + off[1]];
      size = Math.max(...old.vertices.map((v) => Math.hypot(v[0] + off[0] - c[0], v[1] + off[1] - c[1])));
    }
    const shape = $("object-shape").value;
    const round = (x) => Number(x.toPrecision(12));
    const obj = { shape };
    if (shape === "circle" || shape === "cylinder") Object.assign(obj, { center: c, radius: size });
    if (shape === "ellipse" || shape === "elliptic_cylinder") {
      Object.assign(obj, { center: c, semi_axes: [round(size), round(0.6 * size)], angle: 0 });
    }
    if (shape === "polygon" || shape === "prism") {
      const vertices = [];
      for (let i = 0; i < 6; i++) {
        const t = (Math.PI * i) / 3;
        vertices.push([round(c[0] + size * Math.cos(t)), round(c[1] + size * Math.sin(t))]);
      }
      Object.assign(obj, { vertices, offset: [0, 0], angle: 0 });
    }
    if (["cylinder", "elliptic_cylinder", "prism"].includes(shape)) {
      Object.assign(obj, { z_min: typeof old.z_min === "number" ? old.z_min : 0,
        z_max: typeof old.z_max === "number" ? old.z_max : 1 });
    } else {
      obj.z = typeof old.z === "number" ? old.z : 0;
    }
    fillObjectForm(obj);
    syncObject();
  }

  // ------------------------------------------------------------------------------------------
  // plan and draw
  // ------------------------------------------------------------------------------------------

  // options.load as the load input shows it: "fx, fy, fz, mx, my, mz" ("" without a load or for the zero load)
  function formatLoad(load) {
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
  function problemFromForm() {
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

  function fmt(x, digits) {
    if (x === null || x === undefined) return "—";
    if (typeof x !== "number") return String(x);
    if (x === 0) return "0";
    const a = Math.abs(x);
    if (a < 1e-3 || a >= 1e5) return x.toExponential((digits || 4) - 1);
    return String(Number(x.toPrecision(digits || 4)));
  }

  function fmtVector(v) {
    return "(" + v.map((x) => fmt(Math.abs(x) < 1e-12 ? 0 : x, 4)).join(", ") + ")";
  }

  function setValue(id, text, note) {
    const node = $(id);
    node.textContent = text;
    if (note) {
      const small = document.createElement("small");
      small.textContent = note;
      node.appendChild(small);
    }
  }

  function showSummary(r) {
    const first = r.grasps[0];
    setValue("summary-status", r.status);
    $("summary-status").dataset.status = r.status;
    setValue("summary-method", r.method, r.fallback ? "fell back from " + r.fallback.from : "");
    setValue("summary-solver", r.solver || "—");
    setValue("summary-time", fmt(r.wall_time, 3) + " s", "limit " + fmt(r.time_limit, 3) + " s");
    setValue("summary-margin", first ? fmt(first.margin, 4) : "—");
    showQuality(first ? first.quality : null);
    if (first) {
      const c = first.certificate;
      let residuals = "residuals: force " + fmt(c.force_residual, 2) + ", moment " + fmt(c.moment_residual, 2);
      if (typeof c.cone_residual === "number") residuals += ", cone " + fmt(c.cone_residual, 2);
      if (typeof c.residual_limit === "number") residuals += " (limit " + fmt(c.residual_limit, 2) + ")";
      setValue("summary-certificate", c.valid ? "valid" : "INVALID", residuals);
    } else {
      setValue("summary-certificate", "—");
    }
    showPose(r);
    el.summary.hidden = false;
    el.message.textContent = r.message || "";
    el.message.hidden = !r.message;
  }

  // where the grasp holds the object (object.free), or an infeasible fixed pose's near miss
  function showPose(r) {
    const first = r.grasps[0];
    const miss = r.near_miss;
    if (first && first.object) {
      const c = first.object.center || first.object.offset;
      setValue("summary-pose", "moved by " + fmt(first.pose_distance, 4), c ? "to (" + fmt(c[0], 6) + ", " + fmt(c[1], 6) + ")" : "");
    } else if (miss && miss.object) {
      setValue("summary-pose", "near miss " + fmt(miss.pose_distance, 4) + " away",
        miss.proven ? "the nearest graspable pose" : "not proven nearest (" + miss.stopped_by + ")");
    } else if (miss) {
      setValue("summary-pose", miss.proven ? "no near miss" : "near miss not found",
        miss.proven ? "no graspable pose within the object's size" : "stopped by the " + miss.stopped_by);
    } else {
      setValue("summary-pose", first ? "as given" : "—");
    }
  }

  // the Ferrari-Canny quality of the shown grasp (docs/conventions.md, friction)
  function showQuality(q) {
    const node = $("summary-quality");
    node.replaceChildren();
    node.removeAttribute("title");
    delete node.dataset.epsilonL1;
    if (!q) {
      node.textContent = "—";
      return;
    }
    node.dataset.epsilonL1 = String(q.epsilon_l1);
    node.title = "in the " + q.dimension + "-D wrench subspace of the object" + (q.note ? "; " + q.note : "");
    node.append("ε₁ " + fmt(q.epsilon_l1, 4));
    const small = document.createElement("small");
    const linf = document.createElement("span");
    linf.className = "quality-linf";
    linf.textContent = "ε∞ " + (q.epsilon_linf == null ? "n/a" : fmt(q.epsilon_linf, 4));
    if (q.note) linf.title = q.note;
    small.append(linf, ", volume " + fmt(q.volume, 4));
    if (q.load_margin != null) small.append(", load margin " + fmt(q.load_margin, 4));
    node.append(small);
  }

  function showContacts(grasps) {
    el.contacts.innerHTML = "";
    grasps.forEach((grasp, i) => {
      const table = document.createElement("table");
      table.className = "contacts";
      const caption = document.createElement("caption");
      caption.textContent = (grasps.length > 1 ? "Grasp " + (i + 1) + ": " : "") + grasp.contacts.length
        + " contact" + (grasp.contacts.length === 1 ? "" : "s") + ", margin " + fmt(grasp.margin, 4) + ", "
        + grasp.extended_phalanges + " extended phalan" + (grasp.extended_phalanges === 1 ? "x" : "ges")
        + (grasp.quality ? ", ε₁ " + fmt(grasp.quality.epsilon_l1, 4) : "");
      table.appendChild(caption);
      const head = table.createTHead().insertRow();
      const columns = [["Finger"], ["Phalanx"], ["Point"], ["Normal"],
        ["Alpha", "normal force modulus (at most 1)"],
        ["Beta", "tangential force along t (the normal turned by +90 degrees)"],
        ["Gamma", "tangential force along the axis e_z (0 on a circle)"]];
      for (const [name, title] of columns) {
        const th = document.createElement("th");
        th.scope = "col";
        th.textContent = name;
        if (title) {
          th.title = title;
          th.className = "num";
        }
        head.appendChild(th);
      }
      const clean = (x) => (typeof x === "number" && Math.abs(x) < 1e-12 ? 0 : x);
      const body = table.createTBody();
      for (const c of grasp.contacts) {
        const row = body.insertRow();
        row.insertCell().textContent = c.finger;
        row.insertCell().textContent = String(c.phalanx);
        row.insertCell().textContent = fmtVector(c.point);
        row.insertCell().textContent = fmtVector(c.normal);
        const alpha = row.insertCell();
        alpha.textContent = fmt(c.alpha, 4);
        alpha.className = "num";
        const tangential = Array.isArray(c.tangential) ? c.tangential : [0, 0];
        for (const x of tangential.slice(0, 2)) {
          const cell = row.insertCell();
          cell.textContent = fmt(clean(x), 4);
          cell.className = "num";
          if (typeof c.mu === "number") cell.title = "mu " + fmt(c.mu, 4) + ": |(beta, gamma)| ≤ mu alpha";
        }
      }
      if (!grasp.contacts.length) {
        const cell = body.insertRow().insertCell();
        cell.colSpan = columns.length;
        cell.textContent = "no contacts";
      }
      el.contacts.appendChild(table);
    });
  }

  // an SVG document from the server as a node of this page, or null when it is not one
  function importSvg(svgText, caption) {
    const doc = new DOMParser().parseFromString(String(svgText), "image/svg+xml");
    const svg = doc.documentElement;
    if (!svg || svg.nodeName !== "svg" || doc.getElementsByTagName("parsererror").length) return null;
    const node = document.importNode(svg, true);
    node.setAttribute("role", "img");
    node.setAttribute("aria-label", caption);
    return node;
  }

  function showDrawing(svgText, caption) {
    const node = importSvg(svgText, caption);
    if (!node) {
      showGeneral("the drawing could not be read");
      return;
    }
    node.removeAttribute("width");
    node.removeAttribute("height");
    el.drawing.replaceChildren(node);
    el.caption.textContent = caption;
    el.figure.hidden = false;
  }

  // ------------------------------------------------------------------------------------------
  // the approach motion (options.approach): frames along the schedule, drawn by /v1/render with
  // every finger continuous (the states between stages have real controls)
  // ------------------------------------------------------------------------------------------

  const APPROACH_STEPS = 4; // frames per stage after its start
  const APPROACH_FRAME_MS = 350;
  const motion = { problem: null, grasp: null, frames: [], index: 0, timer: null, svgs: new Map(), token: 0 };

  function approachFrames(grasp) {
    const names = grasp.fingers.map((f) => f.name);
    const rest = {};
    grasp.fingers.forEach((f) => { rest[f.name] = { u: f.u.map(() => 0), v: f.v.map(() => 0) }; });
    const frames = [{ stage: 0, s: 1, controls: rest }];
    let prev = rest;
    grasp.approach.forEach((stage, i) => {
      const end = {};
      stage.fingers.forEach((f) => { end[f.name] = { u: f.u, v: f.v }; });
      for (let k = 1; k <= APPROACH_STEPS; k += 1) {
        const s = k / APPROACH_STEPS;
        const controls = {};
        names.forEach((n) => {
          const lerp = (a, b) => a.map((x, j) => x + s * (b[j] - x));
          controls[n] = { u: lerp(prev[n].u, end[n].u), v: lerp(prev[n].v, end[n].v) };
        });
        frames.push({ stage: i + 1, s, controls });
      }
      prev = end;
    });
    return frames;
  }

  function approachCaption() {
    const f = motion.frames[motion.index];
    const n = motion.grasp.approach.length;
    const info = motion.grasp.approach_info || {};
    const proof = info.minimal ? ", proven minimal" : "";
    if (f.stage === 0) return "approach: rest (" + n + " stage" + (n === 1 ? "" : "s") + proof + ")";
    return "approach: stage " + f.stage + " of " + n + ", s = " + fmt(f.s, 2) + proof;
  }

  async function showFrame(index) {
    motion.index = Math.max(0, Math.min(index, motion.frames.length - 1));
    const token = motion.token;
    const f = motion.frames[motion.index];
    el.approachStatus.textContent = approachCaption();
    let svg = motion.svgs.get(motion.index);
    if (svg === undefined) {
      const grasp = { fingers: motion.grasp.fingers.map((g) => ({
        name: g.name, u: f.controls[g.name].u, v: f.controls[g.name].v, alpha: g.u.map(() => 0) })) };
      const drawn = await api("POST", "/v1/render", { problem: motion.problem, grasps: [grasp] });
      if (token !== motion.token) return; // a newer plan replaced this motion
      if (!drawn.ok) {
        stopMotion();
        showServerError(drawn, "problem.", "Drawing the approach");
        return;
      }
      svg = drawn.data;
      motion.svgs.set(motion.index, svg);
    }
    if (token !== motion.token) return;
    showDrawing(svg, approachCaption());
  }

  function stopMotion() {
    if (motion.timer !== null) clearInterval(motion.timer);
    motion.timer = null;
    el.approachPlay.disabled = false;
    el.approachPause.disabled = true;
  }

  function playMotion() {
    if (motion.timer !== null) return;
    if (motion.index >= motion.frames.length - 1) motion.index = -1; // from rest again
    el.approachPlay.disabled = true;
    el.approachPause.disabled = false;
    let busy = false;
    motion.timer = setInterval(async () => {
      if (busy) return;
      if (motion.index >= motion.frames.length - 1) {
        stopMotion();
        return;
      }
      busy = true;
      try {
        await showFrame(motion.index + 1);
      } finally {
        busy = false;
      }
    }, APPROACH_FRAME_MS);
  }

  function stepMotion(direction) {
    stopMotion();
    const cur = motion.frames[motion.index];
    let target = motion.index;
    if (direction > 0) {
      const stage = cur.s === 1 ? cur.stage + 1 : cur.stage;
      target = motion.frames.findIndex((f) => f.stage === stage && f.s === 1);
      if (target < 0) target = motion.frames.length - 1;
    } else {
      const stage = cur.stage - 1; // the previous stage's end, from its end or its middle
      target = stage <= 0 ? 0 : motion.frames.findIndex((f) => f.stage === stage && f.s === 1);
    }
    showFrame(target);
  }

  function setupMotion(problem, grasp) {
    stopMotion();
    motion.token += 1;
    motion.svgs = new Map();
    if (!grasp || !grasp.approach || !grasp.approach.length) {
      el.approachPanel.hidden = true;
      motion.grasp = null;
      return;
    }
    const continuous = JSON.parse(JSON.stringify(problem));
    continuous.hand.fingers.forEach((f) => { f.controls = "continuous"; });
    motion.problem = continuous;
    motion.grasp = grasp;
    motion.frames = approachFrames(grasp);
    motion.index = motion.frames.length - 1; // the grasp itself, as drawn
    el.approachStatus.textContent = approachCaption();
    el.approachPanel.hidden = false;
  }

  el.approachPlay.addEventListener("click", playMotion);
  el.approachPause.addEventListener("click", stopMotion);
  el.approachStep.addEventListener("click", () => stepMotion(1));
  el.approachBack.addEventListener("click", () => stepMotion(-1));

  function resetResult() {
    setupMotion(null, null);
    el.summary.hidden = true;
    el.message.hidden = true;
    el.figure.hidden = true;
    el.drawing.replaceChildren();
    el.contacts.innerHTML = "";
  }

  async function plan(event) {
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
      // no grasp at a fixed pose: its near miss is drawn as a free pose within the object's size
      const miss = !n && r.near_miss && r.near_miss.grasp ? r.near_miss : null;
      const size = problem.object.radius || (problem.object.semi_axes ? Math.max(...problem.object.semi_axes) : 0);
      const drawnProblem = miss ? Object.assign({}, problem, { object: Object.assign({}, problem.object,
        { free: { center: size } }) }) : problem;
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

  // ------------------------------------------------------------------------------------------
  // sweep: a job planning the problem over a grid of one or two of its fields, its map when done
  // ------------------------------------------------------------------------------------------

  const SWEEP_AXES = 2;
  const LINSPACE = ["start", "stop", "num"]; // linspace.0 .. linspace.2 -> the inputs sweep-start-<i>, ...
  const SWEEP_POLL_MS = [150, 250, 400, 600, 800, 1000]; // the poll interval grows to one second
  const SWEEP_ROWS = 1000; // rows read for the summary (the map has every point)
  const SWEEP_STATUSES = ["optimal", "feasible", "infeasible", "timeout", "error"];
  let sweepJob = null; // the job being followed (its latest record), null when none runs
  let sweepCancelling = false;

  const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
  const short = (x) => String(Number(x.toPrecision(6)));
  const axisInput = (part, i) => $("sweep-" + part + "-" + i);

  // the default axes: the object's centre, x then y, each its value +- 2 radii in 11 points
  function setSweepDefaults(problem) {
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
  function suggestFields(problem) {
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

  function toggleAxis2() {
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

  // a panel's status line, and its error box: a message and, below it, a list of lines
  function setStatusOf(node, text, kind) {
    node.textContent = text;
    node.dataset.kind = kind || "";
  }

  function appendError(box, text, lines) {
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

  const setSweepStatus = (text, kind) => setStatusOf(el.sweepStatus, text, kind);
  const showSweepError = (text, lines) => appendError(el.sweepError, text, lines);

  // a 4xx/5xx answer to a sweep request: each error next to the axis or input it names
  function showSweepServerError(result, what) {
    const data = result.data || {};
    const detail = typeof data.detail === "string" ? data.detail : "HTTP " + result.status;
    if (result.status === 401) {
      showAt("token-error", "token", detail);
      showSweepError(detail);
      setSweepStatus(what + ": not authorised — type the server's token above", "error");
      return;
    }
    const errors = Array.isArray(data.errors) ? data.errors : [];
    if (result.status === 422 && errors.length) {
      for (const e of errors) placeSweepError(String(e.field || "body"), String(e.message || ""));
      setSweepStatus(what + ": the server rejected the sweep (see the marked fields)", "error");
      return;
    }
    showSweepError(detail);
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

  function setRunning(running) {
    el.sweepRun.disabled = running;
    el.sweepCancel.hidden = !running;
    el.sweepCancel.disabled = !running;
    if (running) el.sweepPanel.setAttribute("aria-busy", "true");
    else el.sweepPanel.removeAttribute("aria-busy");
  }

  function showProgress(job) {
    const p = job.progress || {};
    const total = Number(p.total) || 0;
    const done = Number(p.done) || 0;
    el.sweepProgress.max = Math.max(total, 1);
    el.sweepProgress.value = Math.min(done, Math.max(total, 1));
    el.sweepProgressText.textContent = done + " / " + total + " " + (p.unit || "points");
    el.sweepProgressRow.hidden = false;
    el.sweepProgressRow.dataset.status = job.status;
    const what = { queued: "Queued", running: "Running" }[job.status];
    if (what) {
      setSweepStatus((sweepCancelling ? "Cancelling" : what) + " sweep " + job.id + "…", "busy");
    }
  }

  async function runSweep(event) {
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

  // poll a job until it ends (the interval grows to a second), ``tick(job)`` at each record:
  // {job} its last record, or {failed, job} with the answer that stopped the following
  async function pollJob(job, tick) {
    let polls = 0;
    let misses = 0;
    while (job.status === "queued" || job.status === "running") {
      tick(job);
      await sleep(SWEEP_POLL_MS[Math.min(polls++, SWEEP_POLL_MS.length - 1)]);
      const polled = await api("GET", job.links.self);
      if (!polled.ok) {
        if ((polled.status === 0 || polled.status === 503) && ++misses < 5) continue; // a passing hiccup
        return { failed: polled, job };
      }
      misses = 0;
      job = polled.data;
    }
    tick(job);
    return { job };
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

  async function cancelSweep() {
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

  function sweepDefaultsFromEditor() {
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


  // ------------------------------------------------------------------------------------------
  // design: hands scored on a set of targets (a design job), its front, its designs, their grasps
  // ------------------------------------------------------------------------------------------

  const dz = {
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
    const data = result.data || {};
    const detail = typeof data.detail === "string" ? data.detail : "HTTP " + result.status;
    if (result.status === 401) {
      showAt("token-error", "token", detail);
      setDesignStatus(what + ": not authorised — type the server's token above", "error");
      showDesignError(detail);
      return;
    }
    const errors = Array.isArray(data.errors) ? data.errors : [];
    showDesignError(detail, errors.map((e) => String(e.field || "body") + ": " + String(e.message || "")));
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

  function setDesignRunning(running) {
    dz.run.disabled = running;
    dz.cancel.hidden = !running;
    dz.cancel.disabled = !running;
    if (running) dz.panel.setAttribute("aria-busy", "true");
    else dz.panel.removeAttribute("aria-busy");
  }

  function showDesignProgress(job) {
    const p = job.progress || {};
    const total = Number(p.total) || 0;
    dz.progress.max = Math.max(total, 1);
    dz.progress.value = Math.min(Number(p.done) || 0, Math.max(total, 1));
    dz.progressText.textContent = (Number(p.done) || 0) + " / " + total + " " + (p.unit || "evaluations");
    dz.progressRow.hidden = false;
    const what = { queued: "Queued", running: "Running" }[job.status];
    if (what) setDesignStatus((designCancelling ? "Cancelling" : what) + " design " + job.id + "…", "busy");
  }

  // a spec from the problem being edited: its fingers' rho (+-2 %) and K (+-1), its object and,
  // for a disc, two of slightly other radii, soft contacts (tolerance 1e-3)
  function designFromProblem() {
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

  async function runDesign(event) {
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

  async function cancelDesign() {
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

  dz.form.addEventListener("submit", runDesign);
  dz.cancel.addEventListener("click", cancelDesign);
  dz.fromProblem.addEventListener("click", designFromProblem);

  el.form.addEventListener("submit", plan);
  el.sweepForm.addEventListener("submit", runSweep);
  el.sweepCancel.addEventListener("click", cancelSweep);
  el.sweepDefaults.addEventListener("click", sweepDefaultsFromEditor);
  el.sweepAxis2.addEventListener("change", toggleAxis2);
  el.json.addEventListener("change", () => {
    try {
      const edited = JSON.parse(el.json.value);
      suggestFields(edited);
      fillObjectForm(edited.object);
    } catch (err) {
      // not JSON (yet): the suggestions stay as they were
    }
  });
  el.select.addEventListener("change", () => loadProblem(el.select.value));
  $("object-shape").addEventListener("change", changeShape);
  for (const id of OBJECT_INPUTS.slice(1)) {
    $(id).addEventListener("input", () => {
      objectDirty = true;
    });
    $(id).addEventListener("change", syncObject);
  }
  el.load.addEventListener("click", () => (listLoaded ? loadProblem(el.select.value) : loadList()));
  el.token.addEventListener("change", () => {
    if (!listLoaded) loadList();
  });
  loadList();
})();
