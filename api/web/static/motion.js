// The approach motion (options.approach): frames along the schedule, drawn by /v1/render with
// every finger continuous (the states between stages have real controls) as a "frame" (captioned
// by whether the state keeps clear of the object and of itself, not as a grasp); the last frame is
// the grasp itself, with its forces and the verifier's verdict.

import { el, fmt } from "./page.js";
import { api } from "./http.js";
import { showServerError } from "./errors.js";
import { showDrawing } from "./result.js";

const APPROACH_STEPS = 4; // frames per stage after its start
const APPROACH_FRAME_MS = 350;
const motion = { given: null, problem: null, grasp: null, frames: [], index: 0, timer: null, svgs: new Map(),
  token: 0 };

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
    let body;
    if (motion.index === motion.frames.length - 1) {
      body = { problem: motion.given, grasps: [motion.grasp] };
    } else {
      const grasp = { fingers: motion.grasp.fingers.map((g) => ({
        name: g.name, u: f.controls[g.name].u, v: f.controls[g.name].v, alpha: g.u.map(() => 0) })) };
      if (motion.grasp.object) { // a free pose: the motion is the one to the object as placed
        grasp.object = motion.grasp.object;
        grasp.pose_distance = motion.grasp.pose_distance;
      }
      const frame = { stage: f.stage, stages: motion.grasp.approach.length };
      body = { problem: motion.problem, grasps: [grasp], frame };
    }
    const drawn = await api("POST", "/v1/render", body);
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

export function stopMotion() {
  if (motion.timer !== null) clearInterval(motion.timer);
  motion.timer = null;
  el.approachPlay.disabled = false;
  el.approachPause.disabled = true;
}

export function playMotion() {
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

export function stepMotion(direction) {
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

export function setupMotion(problem, grasp) {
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
  motion.given = problem;
  motion.problem = continuous;
  motion.grasp = grasp;
  motion.frames = approachFrames(grasp);
  motion.index = motion.frames.length - 1; // the grasp itself, as drawn
  el.approachStatus.textContent = approachCaption();
  el.approachPanel.hidden = false;
}
