// grasp-planner viewer: ES modules, no build step. Talks to the API of the server that serves it.
// This entry module wires the page's controls to the panels (index.html loads it as a module):
// page.js (the elements, shared helpers), http.js, errors.js, object-form.js, plan.js, result.js,
// motion.js (the approach), sweep.js, design.js, problems.js.

import { $, el } from "./page.js";
import { OBJECT_INPUTS, changeShape, fillObjectForm, markObjectDirty, syncObject } from "./object-form.js";
import { plan } from "./plan.js";
import { playMotion, stepMotion, stopMotion } from "./motion.js";
import { cancelSweep, runSweep, suggestFields, sweepDefaultsFromEditor, toggleAxis2 } from "./sweep.js";
import { cancelDesign, designFromProblem, dz, runDesign } from "./design.js";
import { listLoaded, loadList, loadProblem } from "./problems.js";

el.approachPlay.addEventListener("click", playMotion);
el.approachPause.addEventListener("click", stopMotion);
el.approachStep.addEventListener("click", () => stepMotion(1));
el.approachBack.addEventListener("click", () => stepMotion(-1));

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
  $(id).addEventListener("input", markObjectDirty);
  $(id).addEventListener("change", syncObject);
}
el.load.addEventListener("click", () => (listLoaded ? loadProblem(el.select.value) : loadList()));
el.token.addEventListener("change", () => {
  if (!listLoaded) loadList();
});
loadList();
