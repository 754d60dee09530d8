/* scarasim browser tool.  The page draws and converts units (rad <-> deg, m <-> mm); every
 * model number (tool pose, joint positions, IK, workspace, simulation) comes from /api/.
 */
"use strict";

const DEG_PER_RAD = 180 / Math.PI; // unit conversion only
const JOINTS = [
  { key: "theta1", label: "θ1", angle: true },
  { key: "theta2", label: "θ2", angle: true },
  { key: "d3", label: "d3", angle: false },
  { key: "theta4", label: "θ4", angle: true },
];
const COLORS = { main: "#1f4e9a", fore: "#2b8a3e", quill: "#555", tool: "#ff00ff",
  path: "#d62728", ideal: "#777", m: ["#1f77b4", "#2ca02c", "#9467bd"] };

const state = {
  robot: null, workspace: null, unit: "deg", q: [0, 0, 0, 0], pose: null,
  fkSeq: 0, fkTimer: null, sim: null, frame: 0, playing: false, mode: "joints",
  ikAnswer: null, plots: {}, motion: { from: null, to: null },
  runs: [], v3d: null, // runs: up to MAX_RUNS results, newest last (the one played back)
};
const MAX_RUNS = 4;

// --------------------------------------------------------------------------- API

class ApiFailure extends Error {
  constructor(message, status) { super(message); this.status = status; }
}

async function api(path, body) {
  const init = body === undefined ? {} : {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  };
  let resp;
  try { resp = await fetch(path, init); } catch (err) {
    throw new ApiFailure(`the scarasim server does not answer (${err.message}); is it still running?`, 0);
  }
  let data;
  try { data = await resp.json(); } catch (err) {
    throw new ApiFailure(`bad answer from the server (HTTP ${resp.status})`, resp.status);
  }
  if (!resp.ok) {
    const failure = new ApiFailure(data.error || `HTTP ${resp.status}`, resp.status);
    failure.fields = data.fields || null; // edited robot values the server refused, per key
    throw failure;
  }
  return data;
}

function $(id) { return document.getElementById(id); }

function showError(where, message) {
  const el = $(where);
  el.textContent = message ? (where === "error" ? "Error: " : "") + message : "";
  if (where === "error") el.hidden = !message;
  el.classList.toggle("visible", Boolean(message));
}

// --------------------------------------------------------------------------- units

function toDisplay(j, v) {
  if (JOINTS[j].angle) return state.unit === "deg" ? v * DEG_PER_RAD : v;
  return v * 1000; // d3 in mm
}
function fromDisplay(j, v) {
  if (JOINTS[j].angle) return state.unit === "deg" ? v / DEG_PER_RAD : v;
  return v / 1000;
}
function angleToDisplay(v) { return state.unit === "deg" ? v * DEG_PER_RAD : v; }
function angleFromDisplay(v) { return state.unit === "deg" ? v / DEG_PER_RAD : v; }
function angleDigits() { return state.unit === "deg" ? 3 : 5; }
function jointStep(j) { return JOINTS[j].angle ? (state.unit === "deg" ? 0.1 : 0.001) : 0.1; }
function jointDigits(j) { return JOINTS[j].angle ? (state.unit === "deg" ? 2 : 4) : 2; }
function jointUnit(j) { return JOINTS[j].angle ? (state.unit === "deg" ? "deg" : "rad") : "mm"; }

function fmtJoint(j, v) { return toDisplay(j, v).toFixed(jointDigits(j)); }

// --------------------------------------------------------------------------- joints panel

function buildJointRows() {
  const box = $("joint-rows");
  box.innerHTML = "";
  const lim = state.robot.limits;
  JOINTS.forEach((jt, j) => {
    const [lo, hi] = lim[jt.key];
    const row = document.createElement("div");
    row.className = "joint-row";
    const step = jointStep(j);
    const dlo = toDisplay(j, lo), dhi = toDisplay(j, hi);
    row.innerHTML = `
      <label for="${jt.key}-number">${jt.label}</label>
      <input type="range" id="${jt.key}-slider" min="${dlo}" max="${dhi}" step="${step}">
      <input type="number" id="${jt.key}-number" step="any">
      <span class="unit">${jointUnit(j)}</span>
      <span class="range">[${dlo.toFixed(jointDigits(j) > 2 ? 3 : 1)}, ${dhi.toFixed(jointDigits(j) > 2 ? 3 : 1)}]</span>`;
    box.appendChild(row);
    const slider = row.querySelector("input[type=range]");
    const number = row.querySelector("input[type=number]");
    slider.value = toDisplay(j, state.q[j]);
    number.value = fmtJoint(j, state.q[j]);
    slider.addEventListener("input", () => {
      leavePlayback();
      number.value = Number(slider.value).toFixed(jointDigits(j));
      state.q[j] = fromDisplay(j, Number(slider.value));
      scheduleFk(25);
    });
    slider.addEventListener("change", () => scheduleFk(0)); // released: answer at once
    number.addEventListener("input", () => showError("joints-error", "")); // a stale message goes
    number.addEventListener("change", () => {
      leavePlayback();
      const v = Number(number.value);
      if (number.value.trim() === "" || !isFinite(v)) {
        showError("joints-error", `${jt.label}: enter a number`);
        return;
      }
      const q = state.q.slice();
      q[j] = fromDisplay(j, v);
      requestFk(q);
    });
  });
  document.querySelectorAll(".angle-unit").forEach((el) => { el.textContent = state.unit; });
}

function syncJointInputs() {
  JOINTS.forEach((jt, j) => {
    $(`${jt.key}-slider`).value = toDisplay(j, state.q[j]);
    const box = $(`${jt.key}-number`);
    if (box !== document.activeElement) box.value = fmtJoint(j, state.q[j]); // not while typing
  });
}

function scheduleFk(delayMs) {
  clearTimeout(state.fkTimer);
  state.fkSeq++; // an answer still on its way is for an older q: it must not move the slider back
  $("pose-readout").dataset.state = "pending";
  state.fkTimer = setTimeout(() => requestFk(state.q.slice()), delayMs);
}

/* Ask the server for the pose of q; only the answer to the latest request is shown. */
async function requestFk(q) {
  leavePlayback();
  const seq = ++state.fkSeq;
  $("pose-readout").dataset.state = "pending";
  try {
    const ans = await api("/api/fk", { q });
    if (seq !== state.fkSeq) return; // a newer request is on its way, or playback took over
    state.q = ans.q.slice();
    state.pose = ans.pose;
    showError("joints-error", "");
    syncJointInputs();
    renderReadout(ans);
    state.mode = "joints";
    drawRobot(ans.skeleton);
    updateViewMode();
  } catch (err) {
    if (seq !== state.fkSeq) return;
    showError("joints-error", err.message);
    // back to the last configuration the server accepted, which the readout still shows
    // (a box being typed in keeps the refused value, next to the message)
    syncJointInputs();
    $("pose-readout").dataset.state = "ok";
  }
}

/* Back to the joint sliders: playback stops and the next /api/fk answer draws the robot. */
function leavePlayback() {
  if (state.mode !== "playback") return;
  pause();
  state.mode = "joints";
  updateViewMode();
}

function renderReadout(ans) {
  const p = ans.pose;
  $("pose-x").textContent = (p.x * 1000).toFixed(3);
  $("pose-y").textContent = (p.y * 1000).toFixed(3);
  $("pose-z").textContent = (p.z * 1000).toFixed(3);
  $("pose-phi").textContent = angleToDisplay(p.phi).toFixed(angleDigits());
  const ro = $("pose-readout");
  ro.dataset.q = JSON.stringify(ans.q);
  ro.dataset.state = "ok";
}

// --------------------------------------------------------------------------- robot views

const views = {};

function viewBoxes() {
  const r = state.robot, d = r.drawing, R = 1.1 * d.reach;
  const top = Math.max(r.geometry.d1 - r.limits.d3[0] + d.quill_length, r.geometry.d1) + 0.06 * d.reach;
  const bottom = d.floor_z - 0.06 * d.reach;
  return { R, top, bottom };
}

function setupViews() {
  const { R, top, bottom } = viewBoxes();
  const r = state.robot, d = r.drawing;
  const fs = 0.04 * R; // label size in world units
  for (const id of ["top-view", "side-view"]) {
    const svg = $(id);
    while (svg.firstChild) svg.removeChild(svg.firstChild);
  }
  // top view: world coordinates, y flipped so that y points up
  const topSvg = $("top-view");
  topSvg.setAttribute("viewBox", `${-R} ${-R} ${2 * R} ${2 * R}`);
  const tg = svgEl("g", { transform: "scale(1,-1)" }, topSvg);
  const wsPath = svgEl("path", { id: "workspace", class: "workspace" }, tg);
  const grid = svgEl("g", { class: "view-grid" }, tg);
  const labels = svgEl("g", { class: "view-labels", "font-size": fs }, topSvg);
  for (const t of niceTicks(-R, R, 8)) {
    svgEl("line", { x1: t, x2: t, y1: -R, y2: R }, grid);
    svgEl("line", { x1: -R, x2: R, y1: t, y2: t }, grid);
    svgEl("text", { x: t, y: R - 0.01 * R, "text-anchor": "middle" }, labels).textContent = fmtTick(t);
    if (Math.abs(t) > 1e-12) svgEl("text", { x: -R + 0.01 * R, y: -t + fs / 3 }, labels).textContent = fmtTick(t);
  }
  svgEl("text", { x: R - 0.02 * R, y: -0.02 * R, "text-anchor": "end", class: "axis-name" }, labels).textContent = "x [m]";
  svgEl("text", { x: 0.02 * R, y: -R + 1.2 * fs, class: "axis-name" }, labels).textContent = "y [m]";
  const v = {};
  v.idealTop = svgEl("polyline", { class: "ideal-path", fill: "none" }, tg);
  v.pathTop = svgEl("polyline", { class: "sim-path", fill: "none" }, tg);
  svgEl("circle", { cx: 0, cy: 0, r: d.base_radius, class: "base" }, tg);
  v.mainTop = svgEl("line", { class: "main-arm", "stroke-width": 0.045 * d.reach }, tg);
  v.foreTop = svgEl("line", { class: "fore-arm", "stroke-width": 0.032 * d.reach }, tg);
  v.shoulderTop = svgEl("circle", { r: 0.012 * d.reach, class: "joint" }, tg);
  v.elbowTop = svgEl("circle", { r: 0.012 * d.reach, class: "joint" }, tg);
  v.quillTop = svgEl("circle", { r: 0.022 * d.reach, class: "quill" }, tg);
  v.axisTop = svgEl("line", { class: "tool-axis" }, tg);
  v.toolTop = svgEl("circle", { id: "top-tool", r: 0.011 * d.reach, class: "tool" }, tg);
  v.targetTop = svgEl("g", { id: "ik-target", class: "ik-target", visibility: "hidden" }, tg);
  const c = 0.025 * d.reach;
  svgEl("line", { x1: -c, x2: c, y1: -c, y2: c }, v.targetTop);
  svgEl("line", { x1: -c, x2: c, y1: c, y2: -c }, v.targetTop);

  // side view: x right, z up
  const sideSvg = $("side-view");
  sideSvg.setAttribute("viewBox", `${-R} ${-top} ${2 * R} ${top - bottom}`);
  const sg = svgEl("g", { transform: "scale(1,-1)" }, sideSvg);
  const ws = state.workspace;
  svgEl("rect", { x: -R, y: ws.z_min, width: 2 * R, height: Math.max(ws.z_max - ws.z_min, 1e-6), class: "z-range" }, sg);
  const sgrid = svgEl("g", { class: "view-grid" }, sg);
  const slabels = svgEl("g", { class: "view-labels", "font-size": fs }, sideSvg);
  for (const t of niceTicks(-R, R, 8)) {
    svgEl("line", { x1: t, x2: t, y1: bottom, y2: top }, sgrid);
    svgEl("text", { x: t, y: -bottom - 0.01 * R, "text-anchor": "middle" }, slabels).textContent = fmtTick(t);
  }
  for (const t of niceTicks(bottom, top, 4)) {
    svgEl("line", { x1: -R, x2: R, y1: t, y2: t }, sgrid);
    if (t - bottom > 1.6 * fs) { // keep clear of the x labels along the bottom
      svgEl("text", { x: -R + 0.01 * R, y: -t + fs / 3 }, slabels).textContent = fmtTick(t);
    }
  }
  svgEl("text", { x: R - 0.02 * R, y: -bottom - 0.01 * R - 1.1 * fs, "text-anchor": "end", class: "axis-name" }, slabels).textContent = "x [m]";
  svgEl("text", { x: -R + 0.12 * R, y: -top + 1.2 * fs, class: "axis-name" }, slabels).textContent = "z [m]";
  svgEl("line", { x1: -R, x2: R, y1: d.floor_z, y2: d.floor_z, class: "floor" }, sg);
  svgEl("rect", { x: -d.base_radius, y: d.floor_z, width: 2 * d.base_radius, height: r.geometry.d1 - d.floor_z, class: "base" }, sg);
  v.pathSide = svgEl("polyline", { class: "sim-path", fill: "none" }, sg);
  v.mainSide = svgEl("line", { class: "main-arm", "stroke-width": 0.03 * d.reach }, sg);
  v.foreSide = svgEl("line", { class: "fore-arm", "stroke-width": 0.022 * d.reach }, sg);
  v.quillSide = svgEl("line", { class: "quill-rod", "stroke-width": 0.016 * d.reach }, sg);
  v.toolBodySide = svgEl("line", { class: "tool-body", "stroke-width": 0.008 * d.reach }, sg);
  v.toolSide = svgEl("circle", { id: "side-tool", r: 0.011 * d.reach, class: "tool" }, sg);
  Object.assign(views, v);

  // the reachable workspace, from /api/workspace: its boundary polygons (nonzero fill)
  wsPath.setAttribute("d", ws.boundary.map((poly) => "M" + poly.map(([x, y]) => `${x} ${y}`).join("L") + "Z").join(""));
  wsPath.setAttribute("fill-rule", "nonzero");
  views.holesTop = svgEl("g", { id: "holes-top", class: "holes" });
  tg.insertBefore(views.holesTop, views.idealTop);
}

function setLine(el, a, b) {
  el.setAttribute("x1", a[0]); el.setAttribute("y1", a[1]);
  el.setAttribute("x2", b[0]); el.setAttribute("y2", b[1]);
}
function setCircle(el, p) { el.setAttribute("cx", p[0]); el.setAttribute("cy", p[1]); }

/* Draw the robot from the points of /api/fk (skeleton) or of one simulation sample. */
function drawRobot(sk) {
  const v = views;
  const xy = (p) => [p[0], p[1]];
  const xz = (p) => [p[0], p[2]];
  setLine(v.mainTop, xy(sk.shoulder), xy(sk.elbow));
  setLine(v.foreTop, xy(sk.elbow), xy(sk.wrist));
  setCircle(v.shoulderTop, xy(sk.shoulder));
  setCircle(v.elbowTop, xy(sk.elbow));
  setCircle(v.quillTop, xy(sk.wrist));
  const len = 0.12 * state.robot.geometry.L2; // drawn length of the tool's x axis
  setLine(v.axisTop, xy(sk.tool), [sk.tool[0] + len * sk.tool_axis[0], sk.tool[1] + len * sk.tool_axis[1]]);
  setCircle(v.toolTop, xy(sk.tool));
  setLine(v.mainSide, xz(sk.shoulder), xz(sk.elbow));
  setLine(v.foreSide, xz(sk.elbow), xz(sk.wrist));
  setLine(v.quillSide, xz(sk.quill_top), xz(sk.flange));
  setLine(v.toolBodySide, xz(sk.flange), xz(sk.tool));
  setCircle(v.toolSide, xz(sk.tool));
  if (state.v3d) state.v3d.setPose(sk);
}

function updateViewMode() {
  const el = $("view-mode");
  if (state.mode === "playback" && state.sim) {
    const t = state.sim.columns.t[state.frame];
    el.textContent = `showing: simulation (${state.sim.title}) at t = ${t.toFixed(3)} s — move a joint slider to go back`;
    el.classList.add("playback-mode");
  } else {
    el.textContent = "showing: joint sliders";
    el.classList.remove("playback-mode");
  }
}

// --------------------------------------------------------------------------- IK panel

async function solveIk(ev) {
  if (ev) ev.preventDefault();
  const read = (id) => { const s = $(id).value.trim(); const v = Number(s); return s === "" || !isFinite(v) ? s : v; };
  const raw = [read("ik-x"), read("ik-y"), read("ik-z"), read("ik-phi")];
  // numbers converted to SI; anything else goes as typed and the server says what is wrong
  const target = raw.map((v, i) => (typeof v !== "number" ? v : i < 3 ? v / 1000 : angleFromDisplay(v)));
  const msg = $("ik-message");
  msg.className = "ik-message";
  msg.textContent = "solving…";
  try {
    const ans = await api("/api/ik", { target });
    state.ikAnswer = ans;
    renderIk();
  } catch (err) {
    state.ikAnswer = null;
    $("ik-solutions").hidden = true;
    msg.className = "ik-message error";
    msg.textContent = err.message;
  }
}

function renderIk() {
  const ans = state.ikAnswer;
  const msg = $("ik-message"), table = $("ik-solutions");
  if (!ans) return;
  views.targetTop.setAttribute("transform", `translate(${ans.target[0]} ${ans.target[1]})`);
  views.targetTop.setAttribute("visibility", "visible");
  if (!ans.reachable) {
    table.hidden = true;
    msg.className = "ik-message unreachable";
    msg.textContent = "Unreachable: " + ans.message;
    return;
  }
  const nOk = ans.solutions.filter((s) => s.within_limits).length;
  msg.className = "ik-message " + (nOk ? "ok" : "unreachable");
  msg.textContent = nOk === ans.solutions.length ? "Two solutions, both within the joint limits."
    : nOk ? "Two solutions; one is outside the joint limits."
    : "Reachable, but outside the joint limits: " + ans.message;
  const body = table.querySelector("tbody");
  body.innerHTML = "";
  ans.solutions.forEach((s, k) => {
    const tr = document.createElement("tr");
    tr.className = s.within_limits ? "ok" : "bad";
    tr.dataset.elbow = s.elbow;
    const cells = [s.elbow, fmtJoint(0, s.q[0]), fmtJoint(1, s.q[1]), fmtJoint(2, s.q[2]), fmtJoint(3, s.q[3]),
      s.within_limits ? "within limits" : "outside: " + s.violations.join("; ")];
    for (const c of cells) { const td = document.createElement("td"); td.textContent = c; tr.appendChild(td); }
    const td = document.createElement("td");
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = "Apply";
    b.className = "apply";
    b.id = `ik-apply-${s.elbow}`;
    b.disabled = !s.within_limits;
    b.title = s.within_limits ? "move the joints to this solution" : "outside the joint limits";
    b.addEventListener("click", () => { state.q = s.q.slice(); syncJointInputs(); requestFk(s.q.slice()); });
    td.appendChild(b);
    tr.appendChild(td);
    body.appendChild(tr);
  });
  table.hidden = false;
}

function ikFromPose() {
  if (!state.pose) return;
  $("ik-x").value = (state.pose.x * 1000).toFixed(3);
  $("ik-y").value = (state.pose.y * 1000).toFixed(3);
  $("ik-z").value = (state.pose.z * 1000).toFixed(3);
  $("ik-phi").value = angleToDisplay(state.pose.phi).toFixed(angleDigits());
}

// --------------------------------------------------------------------------- simulation panel

function buildMotionInputs() {
  for (const which of ["from", "to"]) {
    const box = $(`motion-${which}`);
    box.innerHTML = "";
    const q = state.motion[which] || state.q;
    JOINTS.forEach((jt, j) => {
      const inp = document.createElement("input");
      inp.type = "number"; inp.step = "any"; inp.id = `motion-${which}-${jt.key}`;
      inp.title = `${jt.label} [${jointUnit(j)}]`;
      inp.value = fmtJoint(j, q[j]);
      inp.addEventListener("change", () => { state.motion[which] = readMotion(which); });
      box.appendChild(inp);
    });
  }
  $("motion-units").textContent = `θ1, θ2 [${state.unit}], d3 [mm], θ4 [${state.unit}]`;
}

function readMotion(which) {
  return JOINTS.map((jt, j) => {
    const s = $(`motion-${which}-${jt.key}`).value.trim();
    const v = Number(s);
    return s === "" || !isFinite(v) ? s : fromDisplay(j, v);
  });
}

function simBody() {
  const num = (id) => { const s = $(id).value.trim(); const v = Number(s); return s === "" || !isFinite(v) ? s : v; };
  const body = { mode: $("sim-mode").value, t_move: num("sim-t-move"), t_end: num("sim-t-end") };
  const dt = num("sim-dt");
  body.dt_out = typeof dt === "number" ? dt / 1000 : dt; // ms on the page, s for the API
  const c = $("sim-case").value;
  if (c === "motion") { body.from = readMotion("from"); body.to = readMotion("to"); } else body.case = c;
  return body;
}

async function runSimulation(ev) {
  if (ev) ev.preventDefault();
  const body = simBody();
  const values = editedValues();
  if (Object.keys(values).length) body.values = values;
  await runRequest({ button: $("sim-run"), status: $("sim-status"), error: "sim-error", what: "simulating",
    path: "/api/simulate", body });
}

/* POST a run (a simulation or a drilling job): a ticking status line, the answer added to the
 * runs, or the server's message (per edited field too, beside each field). */
async function runRequest({ button, status, error, what, path, body, label }) {
  button.disabled = true;
  showError(error, "");
  showFieldErrors({});
  const started = performance.now();
  status.textContent = `${what}…`;
  status.dataset.state = "running";
  const tick = setInterval(() => { status.textContent = `${what}… ${((performance.now() - started) / 1000).toFixed(1)} s`; }, 200);
  try {
    const ans = await api(path, body);
    status.textContent = `${ans.title}: ${ans.n_samples} samples, ${ans.success ? "ok" : "FAILED: " + ans.message}` +
      ` (simulated in ${ans.summary.wall_time_s.toFixed(3)} s, answered in ${((performance.now() - started) / 1000).toFixed(2)} s)`;
    status.dataset.state = "done";
    addRun(ans, label || ans.title, body.values || {});
    return ans;
  } catch (err) {
    status.textContent = "";
    status.dataset.state = "failed";
    if (err.fields && showFieldErrors(err.fields)) { // each message beside its field
      showError(error, `refused robot values: ${Object.keys(err.fields).join(", ")} (see the messages beside them)`);
    } else showError(error, err.message);
    return null;
  } finally {
    clearInterval(tick);
    button.disabled = !state.robot.can_simulate;
  }
}

function fmtList(a, scale, digits) { return a.map((v) => (v * scale).toFixed(digits)).join(" / "); }

/* A new result: the newest of at most MAX_RUNS runs, played back and overlaid on the plots. */
function addRun(sim, title, values) {
  const n = state.runs.length ? state.runs[state.runs.length - 1].number + 1 : 1;
  const edits = Object.entries(values).map(([k, v]) => `${k.replace("controller.", "")} = ${v}`).join(", ");
  state.runs.push({ number: n, sim, label: `run ${n}: ${title}${edits ? " [" + edits + "]" : ""}` });
  while (state.runs.length > MAX_RUNS) state.runs.shift();
  state.sim = sim;
  showResults();
}

function showResults() {
  const sim = state.sim, c = sim.columns, s = sim.summary;
  $("results").hidden = false;
  $("result-title").textContent = `Results: ${sim.title}`;
  const rows = [
    ["max path deviation", `${s.max_path_deviation_mm.toFixed(3)} mm`],
    ["max tracking error θ1 / θ2", `${(1e3 * s.max_tracking_error_theta1_rad).toFixed(3)} / ${(1e3 * s.max_tracking_error_theta2_rad).toFixed(3)} mrad`],
    ["final error θ1 / θ2 / d3", `${(1e3 * s.final_error_theta1_rad).toExponential(2)} / ${(1e3 * s.final_error_theta2_rad).toExponential(2)} mrad / ${(1e3 * s.final_error_d3_m).toFixed(3)} mm`],
    ["peak current m1 / m2 / m3", `${fmtList(s.peak_current_a, 1, 2)} A`],
    ["peak voltage m1 / m2 / m3", `${fmtList(s.peak_voltage_v, 1, 2)} V`],
    ["saturated time m1 / m2 / m3", `${fmtList(s.saturated_time_s, 1, 3)} s`],
    ["settling time (0.1 mm)", `${s.settling_time_s.toFixed(3)} s`],
    ["supply energy", `${s.supply_energy_j.toFixed(2)} J`],
  ];
  $("summary").innerHTML = "";
  const tbl = document.createElement("table");
  for (const [k, v] of rows) {
    const tr = document.createElement("tr");
    const a = document.createElement("th"); a.textContent = k;
    const b = document.createElement("td"); b.textContent = v;
    tr.appendChild(a); tr.appendChild(b); tbl.appendChild(tr);
  }
  $("summary").appendChild(tbl);
  renderRuns();
  buildPlots();
  const toXY = (xs, ys) => xs.map((x, i) => `${x},${ys[i]}`).join(" ");
  views.pathTop.setAttribute("points", toXY(c.x, c.y));
  views.idealTop.setAttribute("points", toXY(sim.ideal_path.x, sim.ideal_path.y));
  views.pathSide.setAttribute("points", toXY(c.x, c.z));
  if (state.v3d) state.v3d.setPath(c.x, c.y, c.z);
  const scrub = $("scrub");
  scrub.max = String(c.t.length - 1);
  pause();
  showFrame(0);
}

const RUN_DASH = ["none", "7 3", "2 2", "9 3 2 3"]; // older runs: the same colours, dashed
const MM = (a) => a.map((v) => (v === null ? null : v * 1000));

/* The series of one plot for every run: the played run first (the cursor follows it, solid),
 * older runs after it, dashed and labelled with their run number. */
function overlay(seriesOf) {
  const played = state.runs.filter((r) => r.sim === state.sim);
  const runs = played.concat(state.runs.filter((r) => r.sim !== state.sim).reverse());
  const many = runs.length > 1;
  return runs.flatMap((run, r) => seriesOf(run.sim, r === 0).map((ser) => Object.assign(ser, {
    label: many ? `${ser.label} (run ${run.number})` : ser.label,
    dash: r === 0 ? ser.dash : RUN_DASH[Math.min(r, RUN_DASH.length - 1)],
    noCursor: ser.noCursor || r > 0, width: r === 0 ? ser.width : 1.2,
  })));
}

function buildPlots() {
  const ang = (a) => a.map(angleToDisplay);
  const au = state.unit;
  const fmt3 = (v) => (v === null ? "-" : v.toFixed(3));
  const timePlots = [];
  const linked = (x, from) => { for (const p of timePlots) if (p !== from) p.hoverAt(x); };
  const mk = (id, opts) => {
    const p = (state.plots[id] = new LinePlot($(id), Object.assign({ xname: "t", format: fmt3, onHover: linked }, opts)));
    if (opts.sortedX !== false) timePlots.push(p);
    return p;
  };
  const mrad = (a) => a.map((v) => (v === null ? null : v * 1000));
  mk("plot-deviation", { title: "Path deviation (tool point from the ideal path)", xlabel: "time [s]", ylabel: "deviation [mm]" }).setData(overlay((sim) => [
    { x: sim.columns.t, y: MM(sim.columns.path_dev), color: COLORS.path, label: "path deviation" },
  ]));
  mk("plot-errors", { title: "Tracking error (joint - reference)", xlabel: "time [s]", ylabel: "error [mrad] / d3 [mm]" }).setData(overlay((sim) => [
    { x: sim.columns.t, y: mrad(sim.columns.e1), color: COLORS.m[0], label: "θ1 [mrad]" },
    { x: sim.columns.t, y: mrad(sim.columns.e2), color: COLORS.m[1], label: "θ2 [mrad]" },
    { x: sim.columns.t, y: MM(sim.columns.e3), color: COLORS.m[2], label: "d3 [mm]" },
  ]));
  mk("plot-joints", { title: "Joint angles", xlabel: "time [s]", ylabel: `angle [${au}]` }).setData(overlay((sim, cur) => {
    const c = sim.columns, t = c.t;
    return [
      { x: t, y: ang(c.q1), color: COLORS.m[0], label: "θ1" },
      { x: t, y: ang(c.q2), color: COLORS.m[1], label: "θ2" },
      ...(cur ? [{ x: t, y: ang(c.q1_ref), color: "#000", dash: "5 3", width: 1, label: "θ1 ref", noCursor: true },
        { x: t, y: ang(c.q2_ref), color: "#555", dash: "5 3", width: 1, label: "θ2 ref", noCursor: true }] : []),
    ];
  }));
  mk("plot-quill", { title: "Quill stroke d3 (grows downward)", xlabel: "time [s]", ylabel: "d3 [mm]" }).setData(overlay((sim, cur) => [
    { x: sim.columns.t, y: MM(sim.columns.q3), color: COLORS.m[2], label: "d3" },
    ...(cur ? [{ x: sim.columns.t, y: MM(sim.columns.q3_ref), color: "#000", dash: "5 3", width: 1, label: "d3 ref", noCursor: true }] : []),
  ]));
  mk("plot-xy-time", { title: "Tool X and Y against time", xlabel: "time [s]", ylabel: "position [mm]" }).setData(overlay((sim) => [
    { x: sim.columns.t, y: MM(sim.columns.x), color: COLORS.m[0], label: "X" },
    { x: sim.columns.t, y: MM(sim.columns.y), color: "#ff7f0e", label: "Y" },
  ]));
  const played = state.sim.columns;
  mk("plot-path", { title: "Tool path Y against X", xlabel: "X [mm]", ylabel: "Y [mm]", equal: true,
    sortedX: false, xname: "X", tOf: (i) => played.t[i] }).setData(overlay((sim, cur) => {
    const c = sim.columns, n = c.x.length - 1;
    return [
      { x: MM(c.x), y: MM(c.y), color: COLORS.path, label: "closed loop",
        markers: cur ? [{ i: 0, color: "#2a2", r: 5.5, fill: "none", cls: "start-marker" }, { i: n, color: "#22a", cls: "end-marker" }] : undefined },
      ...(cur ? [{ x: MM(sim.ideal_path.x), y: MM(sim.ideal_path.y), color: "#000", dash: "5 3", width: 1, label: "ideal path", noCursor: true, noHover: true }] : []),
    ];
  }));
  mk("plot-currents", { title: "Motor currents", xlabel: "time [s]", ylabel: "current [A]" }).setData(
    overlay((sim) => [1, 2, 3].map((j) => ({ x: sim.columns.t, y: sim.columns[`i${j}`], color: COLORS.m[j - 1], label: `motor ${j}` }))));
  const vs = Math.max(...state.sim.supply_voltage);
  mk("plot-voltages", { title: "Armature voltages", xlabel: "time [s]", ylabel: "voltage [V]" }).setData(
    overlay((sim) => [1, 2, 3].map((j) => ({ x: sim.columns.t, y: sim.columns[`v${j}`], color: COLORS.m[j - 1], label: `motor ${j}` }))),
    [{ y: vs, color: "#c00", label: `supply ±${vs} V` }, { y: -vs, color: "#c00" }]);
}

function frameSkeleton(k) {
  const c = state.sim.columns, d1 = state.robot.geometry.d1;
  return {
    shoulder: [0, 0, d1], elbow: [c.elbow_x[k], c.elbow_y[k], d1], wrist: [c.x[k], c.y[k], d1],
    quill_top: [c.x[k], c.y[k], c.quill_top_z[k]], flange: [c.x[k], c.y[k], c.flange_z[k]],
    tool: [c.x[k], c.y[k], c.z[k]], tool_axis: [c.axis_x[k], c.axis_y[k]],
  };
}

/* The one place that shows sample k: robot views (top, side, 3-D), plot cursors, scrub bar,
 * time, the joint sliders and boxes, and the pose readout all show the same instant. */
function showFrame(k) {
  const c = state.sim.columns;
  k = Math.max(0, Math.min(c.t.length - 1, k));
  state.frame = k;
  state.mode = "playback";
  state.fkSeq++; // an /api/fk answer still on its way is for the sliders' old pose: not drawn
  clearTimeout(state.fkTimer);
  drawRobot(frameSkeleton(k));
  if (state.v3d) state.v3d.traceTo(k);
  state.q = [c.q1[k], c.q2[k], c.q3[k], c.q4[k]];
  state.pose = { x: c.x[k], y: c.y[k], z: c.z[k], phi: c.phi[k] };
  syncJointInputs();
  renderReadout({ q: state.q, pose: state.pose });
  for (const p of Object.values(state.plots)) p.setCursor(k);
  $("scrub").value = String(k);
  $("play-time").textContent = `t = ${c.t[k].toFixed(3)} s / ${c.t[c.t.length - 1].toFixed(3)} s`;
  $("play-joints").textContent = `θ1 = ${fmtJoint(0, c.q1[k])}, θ2 = ${fmtJoint(1, c.q2[k])} ${jointUnit(0)}, ` +
    `d3 = ${fmtJoint(2, c.q3[k])} mm, X = ${(c.x[k] * 1000).toFixed(2)} mm, Y = ${(c.y[k] * 1000).toFixed(2)} mm`;
  updateViewMode();
}

function frameAt(time) { // last sample with t <= time
  const t = state.sim.columns.t;
  let lo = 0, hi = t.length - 1;
  if (time >= t[hi]) return hi;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (t[mid] <= time) lo = mid; else hi = mid; }
  return lo;
}

function play() {
  if (!state.sim) return;
  const c = state.sim.columns;
  if (state.frame >= c.t.length - 1) state.frame = 0; // from the start again
  state.playing = true;
  $("play").textContent = "❚❚ Pause";
  $("play").dataset.playing = "true";
  let last = performance.now();
  let simTime = c.t[state.frame];
  const step = (now) => {
    if (!state.playing) return;
    simTime += (now - last) / 1000 * Number($("play-speed").value);
    last = now;
    const k = frameAt(simTime);
    showFrame(k);
    if (k >= c.t.length - 1) { pause(); return; }
    requestAnimationFrame(step);
  };
  requestAnimationFrame(step);
}

function pause() {
  state.playing = false;
  $("play").textContent = "▶ Play";
  $("play").dataset.playing = "false";
}

// --------------------------------------------------------------------------- units toggle

function setUnit(unit) {
  if (unit === state.unit) return;
  const phiField = $("ik-phi");
  const phi = Number(phiField.value);
  const oldMotion = { from: state.motion.from || readMotion("from"), to: state.motion.to || readMotion("to") };
  const phiSi = isFinite(phi) && phiField.value.trim() !== "" ? angleFromDisplay(phi) : null;
  state.unit = unit;
  if (phiSi !== null) phiField.value = angleToDisplay(phiSi).toFixed(angleDigits());
  state.motion = oldMotion;
  buildJointRows();
  buildMotionInputs();
  if (state.pose) $("pose-phi").textContent = angleToDisplay(state.pose.phi).toFixed(angleDigits());
  renderIk();
  if (state.sim) { buildPlots(); showFrame(state.frame); }
}

// --------------------------------------------------------------------------- start

async function start() {
  try {
    const [robot, workspace, cases] = await Promise.all([api("/api/robot"), api("/api/workspace"), api("/api/cases")]);
    state.robot = robot;
    state.workspace = workspace;
    state.q = robot.home.slice();
    $("robot-name").textContent = robot.name;
    $("robot-desc").textContent = `${robot.description} — L1 = ${robot.geometry.L1} m, L2 = ${robot.geometry.L2} m, ` +
      `reach ${workspace.r_min.toFixed(3)} … ${workspace.r_max.toFixed(3)} m`;
    const sel = $("sim-case");
    for (const c of cases.cases) {
      const o = document.createElement("option"); o.value = c.name; o.textContent = `${c.name} (Fig. ${c.figure})`; sel.appendChild(o);
    }
    const o = document.createElement("option"); o.value = "motion"; o.textContent = "motion between two poses"; sel.appendChild(o);
    sel.value = cases.cases.length >= 3 ? cases.cases[2].name : sel.value;
    sel.addEventListener("change", () => { $("motion-rows").hidden = sel.value !== "motion"; });
    $("sim-t-move").value = cases.t_move_s;
    $("sim-t-end").value = cases.t_end_s;
    if (!robot.can_simulate) {
      $("sim-run").disabled = true;
      $("sim-status").textContent = `robot '${robot.name}' has no dynamics or controller data: kinematics only`;
    }
    setupViews();
    start3d();
    buildJointRows();
    buildMotionInputs();
    $("from-current").addEventListener("click", () => { state.motion.from = state.q.slice(); buildMotionInputs(); });
    $("to-current").addEventListener("click", () => { state.motion.to = state.q.slice(); buildMotionInputs(); });
    $("ik-form").addEventListener("submit", solveIk);
    $("ik-from-pose").addEventListener("click", ikFromPose);
    $("sim-form").addEventListener("submit", runSimulation);
    $("play").addEventListener("click", () => (state.playing ? pause() : play()));
    $("scrub").addEventListener("input", () => { pause(); showFrame(Number($("scrub").value)); });
    document.querySelectorAll("input[name=unit]").forEach((r) => r.addEventListener("change", () => setUnit(r.value)));
    await requestFk(state.q.slice());
    ikFromPose(); // a reachable target to start from
    await startBench();
    document.body.dataset.ready = "true";
  } catch (err) {
    showError("error", err.message);
  }
}

window.addEventListener("DOMContentLoaded", start); // after bench.js and the 3-D module
