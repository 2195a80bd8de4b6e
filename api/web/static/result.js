// The plan's answer shown: the summary (status, method, time, margin, quality, certificate, pose),
// the contacts of every grasp, and the drawing.

import { $, el, fmt, fmtVector, importSvg } from "./page.js";
import { showGeneral } from "./errors.js";

function setValue(id, text, note) {
  const node = $(id);
  node.textContent = text;
  if (note) {
    const small = document.createElement("small");
    small.textContent = note;
    node.appendChild(small);
  }
}

export function showSummary(r) {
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
      miss.proven ? "no graspable pose within the object's size" : "not a proof (" + miss.stopped_by + ")");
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

export function showContacts(grasps) {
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

export function showDrawing(svgText, caption) {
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
