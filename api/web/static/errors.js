// Errors next to their fields: a server's 4xx/5xx answer to a problem placed at the inputs that
// show the fields it names (the rest under the JSON), and the plan form's status line.

import { $, el } from "./page.js";

// inputs holding a field of the problem: the server's error field -> the element showing it (a
// field before the fields it is part of: the first that names the error's field or its parent wins)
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
  "object.free.center": "object-free",
  "object.free.angle": "object-free-angle",
  "object.free.radius": "object-free-radius",
  "object.free": "object-free",
};

// the errors shown in some parts of the page (default: the problem form and the plan result)
export function clearErrors(parts) {
  for (const part of parts || [el.form, el.results]) {
    part.querySelectorAll(".error").forEach((node) => {
      node.hidden = true;
      node.textContent = "";
    });
    part.querySelectorAll("[aria-invalid]").forEach((node) => node.removeAttribute("aria-invalid"));
  }
}

export function showAt(errorId, inputId, text) {
  const node = $(errorId);
  const line = document.createElement("span");
  line.className = "error-line";
  line.textContent = text;
  if (node.childNodes.length) node.appendChild(document.createElement("br"));
  node.appendChild(line);
  node.hidden = false;
  if (inputId) $(inputId).setAttribute("aria-invalid", "true");
}

export function showJsonError(field, message) {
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

export function showGeneral(text) {
  el.generalError.textContent = text;
  el.generalError.hidden = false;
}

// an answer's own detail, else its HTTP status
export function detailOf(result) {
  const data = result.data || {};
  return typeof data.detail === "string" ? data.detail : "HTTP " + result.status;
}

// a 401 answer: the token input marked, the panel's status line and error box (when it has one)
// say why; true when the answer was one
export function showUnauthorised(result, what, setPanelStatus, showPanelError) {
  if (result.status !== 401) return false;
  const detail = detailOf(result);
  showAt("token-error", "token", detail);
  setPanelStatus(what + ": not authorised — type the server's token above", "error");
  if (showPanelError) showPanelError(detail);
  return true;
}

// a 4xx/5xx answer; prefix: the path of the problem in the request body ("" for /v1/plan)
export function showServerError(result, prefix, what) {
  if (showUnauthorised(result, what, setStatus)) return;
  const data = result.data || {};
  const detail = detailOf(result);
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

// the form input showing a field or one of its parts: {input, rest} ("options.load.force.2" -> load, "force.2");
// null when there is none or it is hidden (a key the object's shape has no input for: under the JSON)
function inputFor(field) {
  for (const [key, input] of Object.entries(FIELD_INPUTS)) {
    if ($(input).closest("[hidden]")) continue;
    if (field === key) return { input, rest: "" };
    if (field.startsWith(key + ".")) return { input, rest: field.slice(key.length + 1) };
  }
  return null;
}

export function setStatus(text, kind) {
  el.status.textContent = text;
  el.status.dataset.kind = kind || "";
}
