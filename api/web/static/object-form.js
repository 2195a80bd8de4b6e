// The object editor: a form over the problem JSON's "object" (docs/contract.md, convex objects),
// read back into the JSON when edited.

import { $, el } from "./page.js";
import { showAt } from "./errors.js";

export const OBJECT_INPUTS = ["object-shape", "object-center", "object-radius", "object-semi-axes", "object-vertices",
  "object-offset", "object-angle", "object-z", "object-heights", "object-free", "object-free-angle",
  "object-free-radius"];
export let objectDirty = false;

// object.free (docs/contract.md, free pose): its keys, their inputs and what a value is; a key is
// the shape's when its input is (index.html's data-shapes: the angle for an ellipse, a polygon
// and their extrusions, the radius for a circle and a cylinder, the centre for every shape)
const FREE_FIELDS = [["center", "object-free", "a half-width"], ["angle", "object-free-angle", "the angle's half-width"],
  ["radius", "object-free-radius", "the radius's half-width"]];
// the optional keys and their defaults: a key the JSON leaves out stays out while the form says its default
const DEFAULTS = { offset: [0, 0], angle: 0, z: 0 };

const usedBy = (id, shape) => $(id).closest("[data-shapes]").dataset.shapes.split(" ").includes(shape);

function showShapeFields(shape) {
  document.querySelectorAll("#object-fieldset [data-shapes]").forEach((node) => {
    node.hidden = !node.dataset.shapes.split(" ").includes(shape);
  });
}

const joined = (v) => (Array.isArray(v) ? v.map(String).join(", ") : "");
const numberText = (v) => (typeof v === "number" ? String(v) : "");
const isObject = (v) => typeof v === "object" && v !== null && !Array.isArray(v);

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
  const free = isObject(obj.free) ? obj.free : {};
  $("object-free").value = typeof free.center === "number" ? String(free.center) : joined(free.center);
  $("object-free-angle").value = numberText(free.angle);
  $("object-free-radius").value = numberText(free.radius);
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

// the object the form describes, over base (the JSON's object: the keys the form does not show
// stay as they are): {value} or {errors: [[input id, message], ...]}
function objectFromForm(base) {
  const shape = $("object-shape").value;
  if (!isObject(base) || base.shape !== shape) base = { shape };
  const out = { ...base };
  const errors = [];
  const take = (id, count, names, key, single) => {
    const got = numbersOf($(id).value, count, names);
    if (got.error) errors.push([id, got.error]);
    else {
      const value = single ? got.value[0] : got.value;
      if (!(key in base) && key in DEFAULTS && JSON.stringify(value) === JSON.stringify(DEFAULTS[key])) return got;
      out[key] = value;
    }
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
  // object.free: each key the shape has from its input (empty: no such key; the centre one
  // half-width or "wx, wy"), the keys of other shapes as the JSON has them
  const free = isObject(base.free) ? { ...base.free } : {};
  for (const [key, id, names] of FREE_FIELDS) {
    if (!usedBy(id, shape)) continue;
    const raw = $(id).value.trim();
    if (raw === "") {
      delete free[key];
      continue;
    }
    const pair = key === "center" && raw.includes(",");
    const got = numbersOf(raw, pair ? 2 : 1, pair ? "wx, wy" : names);
    if (got.error) errors.push([id, got.error]);
    else if (got.value.some((w) => w < 0)) errors.push([id, "a half-width is >= 0 (got " + raw + ")"]);
    else free[key] = pair ? got.value : got.value[0];
  }
  if (Object.keys(free).length) out.free = free;
  else if (isObject(base.free)) delete out.free; // its last key emptied (a null free stays as it was)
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
  return writeObject(null);
}

// the form over base (null: the JSON's own object) -> the JSON's object
function writeObject(base) {
  clearObjectErrors();
  let problem;
  try {
    problem = JSON.parse(el.json.value);
  } catch (err) {
    problem = null; // the JSON itself is broken: planning says so next to it
  }
  const got = objectFromForm(base || (isObject(problem) ? problem.object : null));
  if (got.errors) {
    for (const [id, message] of got.errors) showAt(id + "-error", id, message);
    return false;
  }
  if (!isObject(problem)) return true;
  problem.object = got.value;
  el.json.value = JSON.stringify(problem, null, 2);
  objectDirty = false;
  return true;
}

// a new shape keeps the object's place and size: a circle's radius, the larger semi-axis, the
// polygon's largest distance from its vertices' mean; and the keys of its free region it has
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
  if (isObject(old.free)) {
    const free = {};
    for (const [key, id] of FREE_FIELDS) if (key in old.free && usedBy(id, shape)) free[key] = old.free[key];
    if (Object.keys(free).length) obj.free = free;
  }
  fillObjectForm(obj);
  writeObject(obj);
}

// an input of the form was edited: the JSON takes the form at its next change, or before planning
export function markObjectDirty() {
  objectDirty = true;
}
