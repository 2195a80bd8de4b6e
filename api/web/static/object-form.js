// The object editor: a form over the problem JSON's "object" (docs/contract.md, convex objects),
// read back into the JSON when edited.

import { $, el } from "./page.js";
import { showAt } from "./errors.js";

export const OBJECT_INPUTS = ["object-shape", "object-center", "object-radius", "object-semi-axes", "object-vertices",
  "object-offset", "object-angle", "object-z", "object-heights", "object-free"];
export let objectDirty = false;

function showShapeFields(shape) {
  document.querySelectorAll("#object-fieldset [data-shapes]").forEach((node) => {
    node.hidden = !node.dataset.shapes.split(" ").includes(shape);
  });
}

const joined = (v) => (Array.isArray(v) ? v.map(String).join(", ") : "");

export function fillObjectForm(obj) {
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
export function syncObject() {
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
export function changeShape() {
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

// an input of the form was edited: the JSON takes the form at its next change, or before planning
export function markObjectDirty() {
  objectDirty = true;
}
