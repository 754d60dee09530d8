/* scarasim browser tool, the workbench panels: robot values to edit (checked by the server,
 * its message beside each field), the runs to compare, CSV export of a run, drilling jobs.
 * Shares app.js's globals (state, api, $, showError, views, ...).
 */
"use strict";

const bench = { fields: [], jobs: [], jobText: null, jobName: null, planned: null };

// --------------------------------------------------------------------------- robot values

function fieldId(key) { return "edit-" + key.replace(/\./g, "-"); }

function buildEditFields(answer) {
  bench.fields = answer.fields;
  const box = $("edit-fields");
  box.innerHTML = "";
  const groups = {};
  for (const f of answer.fields) (groups[f.group] = groups[f.group] || []).push(f);
  for (const [name, fields] of Object.entries(groups)) {
    const fs = document.createElement("fieldset");
    fs.className = "edit-group";
    fs.innerHTML = `<legend>${name}</legend>`;
    for (const f of fields) {
      const row = document.createElement("div");
      row.className = "edit-row";
      row.title = f.key; // the robot file's name of the value
      row.innerHTML = `<label for="${fieldId(f.key)}">${f.label}</label>` +
        `<input type="number" step="any" id="${fieldId(f.key)}" data-key="${f.key}" value="${f.value}">` +
        `<span class="unit">${f.unit}</span><div class="field-error" id="${fieldId(f.key)}-error" role="alert"></div>`;
      fs.appendChild(row);
      const input = row.querySelector("input");
      input.addEventListener("input", () => { // a stale message goes with the value it was for
        $(`${fieldId(f.key)}-error`).textContent = "";
        input.classList.toggle("edited", input.value.trim() !== String(f.value));
        input.classList.remove("invalid");
      });
    }
    box.appendChild(fs);
  }
  $("edit-note").textContent = "";
}

/* The values changed from the robot file's, as the server wants them: dotted key -> number
 * (anything not a number goes as typed, for the server to name). */
function editedValues() {
  const out = {};
  for (const f of bench.fields) {
    const text = $(fieldId(f.key)).value.trim();
    if (text === String(f.value)) continue;
    const v = Number(text);
    out[f.key] = text === "" || !isFinite(v) ? text : v;
  }
  return out;
}

/* Each field's message beside it; true when every refused key has a field to show it. */
function showFieldErrors(fields) {
  for (const f of bench.fields) {
    const msg = fields[f.key] || "";
    $(`${fieldId(f.key)}-error`).textContent = msg;
    $(fieldId(f.key)).classList.toggle("invalid", Boolean(msg));
  }
  const shown = new Set(bench.fields.map((f) => f.key));
  return Object.keys(fields).length > 0 && Object.keys(fields).every((k) => shown.has(k));
}

function resetEdits() {
  for (const f of bench.fields) {
    const input = $(fieldId(f.key));
    input.value = f.value;
    input.classList.remove("edited", "invalid");
  }
  showFieldErrors({});
}

// --------------------------------------------------------------------------- runs

function renderRuns() {
  const list = $("runs");
  list.innerHTML = "";
  for (const run of state.runs) {
    const li = document.createElement("li");
    li.className = run.sim === state.sim ? "played" : "";
    li.dataset.run = String(run.number);
    const s = run.sim.summary;
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = run.sim === state.sim ? "playing" : "play";
    b.disabled = run.sim === state.sim;
    b.addEventListener("click", () => { state.sim = run.sim; showResults(); });
    li.append(`${run.label}: max path deviation ${s.max_path_deviation_mm.toFixed(3)} mm `, b);
    list.appendChild(li);
  }
}

function clearOlderRuns() {
  state.runs = state.runs.filter((r) => r.sim === state.sim);
  if (state.sim) showResults();
}

const CSV_COLUMNS = [["t", "s"], ["q1", "rad"], ["q2", "rad"], ["q3", "m"], ["q4", "rad"],
  ["q1_ref", "rad"], ["q2_ref", "rad"], ["q3_ref", "m"], ["q4_ref", "rad"], ["x", "m"], ["y", "m"],
  ["z", "m"], ["phi", "rad"], ["i1", "A"], ["i2", "A"], ["i3", "A"], ["v1", "V"], ["v2", "V"], ["v3", "V"],
  ["e1", "rad"], ["e2", "rad"], ["e3", "m"], ["path_dev", "m"]];

/* The played run as CSV: one header line with units, one line per sample (SI units). */
function runCsv(sim) {
  const c = sim.columns;
  const lines = [CSV_COLUMNS.map(([n, u]) => `${n} [${u}]`).join(",")];
  for (let i = 0; i < c.t.length; i++) lines.push(CSV_COLUMNS.map(([n]) => (c[n][i] === null ? "" : c[n][i])).join(","));
  return lines.join("\n") + "\n";
}

function exportCsv() {
  if (!state.sim) return;
  const name = state.sim.title.replace(/[^A-Za-z0-9]+/g, "_").replace(/^_|_$/g, "");
  saveBlob(new Blob([runCsv(state.sim)], { type: "text/csv" }), `${name}.csv`);
}

// --------------------------------------------------------------------------- drilling

function buildJobChoice(answer) {
  bench.jobs = answer.jobs;
  const sel = $("drill-example");
  sel.innerHTML = "";
  for (const j of answer.jobs) {
    const o = document.createElement("option");
    o.value = j.name; o.textContent = j.name; sel.appendChild(o);
  }
  const chosen = () => {
    const job = bench.jobs.find((j) => j.name === sel.value);
    if (job) loadJob(job.text, job.name);
  };
  sel.addEventListener("change", () => { $("drill-file").value = ""; chosen(); });
  chosen();
}

function readJobFile() {
  const file = $("drill-file").files[0];
  if (!file) return;
  const reader = new FileReader();
  reader.onload = () => loadJob(String(reader.result), file.name);
  reader.onerror = () => showError("drill-error", `${file.name}: cannot be read`);
  reader.readAsText(file);
}

/* A job chosen: the server checks it and plans its holes (no simulation yet); they are drawn. */
async function loadJob(text, name) {
  bench.jobText = text;
  bench.jobName = name;
  showError("drill-error", "");
  $("drill-holes").hidden = true;
  $("drill-summary").innerHTML = "";
  try {
    const plan = await api("/api/drill", { toml: text, name, plan_only: true });
    bench.planned = plan;
    drawJob(plan.holes, plan.plate);
    $("drill-status").textContent = `${name}: ${plan.holes.length} holes, plate at z = ${(plan.plate.surface_z * 1000).toFixed(1)} mm`;
  } catch (err) {
    bench.planned = null;
    drawJob([], null);
    $("drill-status").textContent = "";
    showError("drill-error", err.message);
  }
}

function drawJob(holes, plate) {
  const g = views.holesTop;
  while (g.firstChild) g.removeChild(g.firstChild);
  if (holes.length) {
    const xs = holes.map((h) => h.x), ys = holes.map((h) => h.y), m = 0.03;
    const x0 = Math.min(...xs) - m, y0 = Math.min(...ys) - m;
    svgEl("rect", { x: x0, y: y0, width: Math.max(...xs) + m - x0, height: Math.max(...ys) + m - y0, class: "plate" }, g);
    holes.forEach((h) => svgEl("circle", { cx: h.x, cy: h.y, r: 0.004, class: "hole", "data-hole": h.number }, g));
  }
  if (state.v3d) state.v3d.setJob(holes, plate ? plate.surface_z : 0);
}

async function runJob() {
  if (!bench.jobText) return;
  const values = editedValues();
  const body = { toml: bench.jobText, name: bench.jobName };
  if (Object.keys(values).length) body.values = values;
  const ans = await runRequest({ button: $("drill-run"), status: $("drill-status"), error: "drill-error",
    what: "drilling", path: "/api/drill", body });
  if (ans) showDrill(ans.drill);
}

function showDrill(d) {
  const s = d.summary;
  $("drill-summary").innerHTML = "";
  const tbl = document.createElement("table");
  const rows = [["cycle time", `${s.cycle_time_s.toFixed(3)} s`], ["holes within tolerance", `${s.holes_ok} of ${s.n_holes}`],
    ["max x-y error", `${(1000 * s.max_position_error_mm).toFixed(3)} µm (tolerance ${(1000 * d.plate.tol_xy_mm).toFixed(0)} µm)`],
    ["max depth error", `${(1000 * s.max_depth_error_mm).toFixed(3)} µm (tolerance ${(1000 * d.plate.tol_depth_mm).toFixed(0)} µm)`],
    ["result", s.success ? "ok" : s.message]];
  for (const [k, v] of rows) {
    const tr = tbl.insertRow();
    const th = document.createElement("th"); // styled as the run summary's keys
    th.textContent = k;
    tr.appendChild(th);
    tr.insertCell().textContent = v;
  }
  $("drill-summary").appendChild(tbl);
  const body = $("drill-holes").querySelector("tbody");
  body.innerHTML = "";
  for (const h of d.holes) {
    const ok = h.xy_error_mm <= d.plate.tol_xy_mm && Math.abs(h.depth_error_mm) <= d.plate.tol_depth_mm;
    const tr = body.insertRow();
    tr.className = ok ? "ok" : "bad";
    for (const v of [h.number, (1000 * h.x).toFixed(1), (1000 * h.y).toFixed(1), (1000 * h.depth).toFixed(1),
      (1000 * h.xy_error_mm).toFixed(4), (1000 * h.depth_error_mm).toFixed(3), h.time_s.toFixed(3), ok ? "ok" : "out of tolerance"]) {
      tr.insertCell().textContent = String(v);
    }
  }
  $("drill-holes").hidden = false;
  drawJob(d.holes, d.plate);
}

// --------------------------------------------------------------------------- start

async function startBench() {
  const [params, jobs] = await Promise.all([api("/api/parameters"), api("/api/jobs")]);
  buildEditFields(params);
  $("edit-reset").addEventListener("click", resetEdits);
  $("runs-clear").addEventListener("click", clearOlderRuns);
  $("export-csv").addEventListener("click", exportCsv);
  $("drill-file").addEventListener("change", readJobFile);
  $("drill-run").addEventListener("click", runJob);
  $("drill-run").disabled = !state.robot.can_simulate;
  // a stale message goes when its input changes
  for (const id of ["sim-case", "sim-mode", "sim-t-move", "sim-t-end", "sim-dt"]) $(id).addEventListener("input", () => showError("sim-error", ""));
  $("motion-rows").addEventListener("input", () => showError("sim-error", ""));
  for (const id of ["ik-x", "ik-y", "ik-z", "ik-phi"]) {
    $(id).addEventListener("input", () => { if ($("ik-message").classList.contains("error")) { $("ik-message").textContent = ""; $("ik-message").className = "ik-message"; } });
  }
  buildJobChoice(jobs);
}

/* The 3-D view, once the three.js module has loaded (it may not: then the top and side views
 * stay, and the page says why). */
function start3d() {
  const msg = $("view-3d-message");
  if (!window.View3D) { msg.textContent = "3-D view unavailable: three.js did not load"; return; }
  try {
    state.v3d = new window.View3D($("view-3d"), state.robot, state.workspace);
  } catch (err) {
    msg.textContent = `3-D view unavailable: ${err.message}`;
  }
}

/* What the page shows, for tests and scripts: the 3-D view's tool point (m, base frame), the
 * current sample and the pose readout. */
window.scarasim = {
  toolPoint: () => (state.v3d ? state.v3d.toolPoint() : null),
  frame: () => state.frame,
  mode: () => state.mode,
  runs: () => state.runs.map((r) => r.label),
  csv: () => (state.sim ? runCsv(state.sim) : null),
};
