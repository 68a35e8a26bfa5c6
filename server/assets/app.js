// biped serve: every change of a setting re-designs the gait (a newer request stops the older
// one, here by aborting it and on the server by the tab's client id), then simulates it and
// redraws. A failed design shows its error and keeps the last good gait on screen. The shown
// gait can be pushed (the walk then shows the pushed robot recover or fall) and its basin of
// attraction drawn as the server streams it in.
"use strict";

const $ = (id) => document.getElementById(id);
const KEYS = ["speed", "slope", "max_torque", "mu", "clearance", "degree", "kp", "kd"];
const DEBOUNCE_MS = 10;
const client = "tab-" + Math.random().toString(36).slice(2, 14);
const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"];

let models = [];
let good = null;
let inflight = null;
let timer = null;
let changedAt = 0;
let animation = null;
let basinRun = null;
let pushRun = null;

function setState(state, text) {
  document.body.dataset.state = state;
  $("status").textContent = text;
}

function showError(message) {
  const box = $("error");
  box.textContent = message;
  box.hidden = false;
}

function clearError() {
  $("error").hidden = true;
  $("error").textContent = "";
}

async function api(path, body, signal) {
  const init = body === undefined ? { signal } : {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body), signal,
  };
  const response = await fetch(path, init);
  const json = await response.json().catch(() => null);
  if (!response.ok || json === null) {
    const error = new Error(json && json.error ? json.error.message : `${path}: HTTP ${response.status}`);
    error.kind = json && json.error ? json.error.kind : "http";
    throw error;
  }
  return json;
}

function currentModel() {
  return models.find((m) => m.name === $("model").value);
}

// A field's number; a field that holds none is an error here (sending `null` would quietly mean
// "the problem's value").
function numberOf(key) {
  const value = $(key).valueAsNumber;
  if (!Number.isFinite(value)) throw new Error(`${key}: "${$(key).value}" is not a number`);
  return value;
}

function settings() {
  const model = currentModel();
  const body = { model: model.name, client };
  for (const key of ["speed", "slope", "max_torque", "mu", "degree"]) body[key] = numberOf(key);
  if (model.problem.clearance !== null) body.clearance = numberOf("clearance");
  if (!$("search-gains").checked) body.gains = { kp: numberOf("kp"), kd: numberOf("kd") };
  // The last gait shown starts the design: a slider's step away, it is a few iterations off.
  if (good && good.model === model.name) body.start = gaitOf(good.design);
  return body;
}

function setValue(key, value) {
  $(key).value = value;
  $(key + "-range").value = value;
}

function selectModel() {
  const model = currentModel();
  const p = model.problem;
  for (const key of ["speed", "slope", "max_torque", "mu", "degree"]) setValue(key, p[key]);
  const clearance = p.clearance !== null;
  setValue("clearance", clearance ? p.clearance : 0);
  for (const id of ["clearance", "clearance-range"]) $(id).disabled = !clearance;
  good = null;
  schedule();
}

function gainsEnabled() {
  const fixed = !$("search-gains").checked;
  for (const key of ["kp", "kd"]) for (const id of [key, key + "-range"]) $(id).disabled = !fixed;
}

function schedule() {
  changedAt = performance.now();
  clearTimeout(timer);
  timer = setTimeout(redesign, DEBOUNCE_MS);
}

async function redesign() {
  let body;
  try {
    body = settings();
  } catch (error) {
    showError(error.message);
    setState("error", "the last good gait stays on screen");
    return;
  }
  if (inflight) inflight.abort();
  const controller = new AbortController();
  inflight = controller;
  const started = changedAt;
  setState("busy", "designing...");
  try {
    const sent = performance.now();
    const design = await api("/api/design", body, controller.signal);
    const designed = performance.now();
    const simulation = await api("/api/simulate",
      { model: body.model, gait: design, steps: 6, sample_interval: 1 / 60, client }, controller.signal);
    if (controller !== inflight) return;
    const simulated = performance.now();
    good = { design, simulation, model: body.model };
    clearError();
    show(good);
    document.body.dataset.shownSpeed = String(body.speed);
    // Where the time went: waiting (debounce, an older request), designing, simulating, drawing.
    const now = performance.now();
    document.body.dataset.timings = JSON.stringify({ wait: sent - started, design: designed - sent, simulate: simulated - designed, draw: now - simulated });
    const ms = performance.now() - started;
    document.body.dataset.latencyMs = ms.toFixed(1);
    document.body.dataset.designs = String(Number(document.body.dataset.designs) + 1);
    setState("idle", `designed in ${(design.seconds * 1000).toFixed(0)} ms; ${ms.toFixed(0)} ms from the change to the drawing`);
  } catch (error) {
    if (error.name === "AbortError" || error.kind === "superseded" || controller !== inflight) return;
    showError(error.message);
    setState("error", good ? "the last good gait stays on screen" : "no gait yet");
  } finally {
    if (controller === inflight) inflight = null;
  }
}

function fixed(value, digits) {
  return typeof value === "number" ? value.toFixed(digits) : "-";
}

function show({ design, simulation }) {
  $("cost").textContent = fixed(design.cost, 4);
  $("step-length").textContent = fixed(design.step_length, 4);
  $("period").textContent = fixed(design.period, 4);
  $("delta-zero").textContent = fixed(design.delta_zero_sq, 4);
  $("radius").textContent = fixed(design.spectral_radius, 4);
  $("verdict").textContent = design.verdict || "-";
  if (design.gains && $("search-gains").checked) {
    setValue("kp", +design.gains.kp.toPrecision(4));
    setValue("kd", +design.gains.kd.toPrecision(4));
  }
  for (const id of ["download-gait", "download-csv", "download-figures", "push", "basin"]) $(id).disabled = false;
  drawFigures(design, simulation);
  // A new gait: the old push and basin no longer describe it.
  if (basinRun) basinRun.abort();
  if (pushRun) pushRun.abort();
  $("push-verdict").textContent = "";
  $("unpush").disabled = true;
  delete document.body.dataset.push;
  animate(simulation);
}

// The gait file of a design answer (without what the server adds).
function gaitOf(design) {
  const gait = { ...design };
  delete gait.seconds;
  return gait;
}

// --- push and basin ----------------------------------------------------------------------

async function push() {
  if (!good) return;
  if (pushRun) pushRun.abort();
  const controller = new AbortController();
  pushRun = controller;
  const shown = good;
  let body;
  try {
    body = { model: shown.model, gait: gaitOf(shown.design), phase: numberOf("push-phase"), impulse: numberOf("push-impulse"),
      at: $("push-at").value, client: client + "-push" };
  } catch (error) {
    $("push-verdict").textContent = error.message;
    return;
  }
  $("push-verdict").textContent = "pushing...";
  try {
    const pushed = await api("/api/push", body, controller.signal);
    if (controller !== pushRun || shown !== good) return;
    const v = pushed.verdict;
    const how = v.survived ? `recovered: back on the gait within ${v.steps} steps`
      : v.outcome ? `${v.in_step === 0 ? "the pushed step" : `step ${v.in_step} after the push`} failed: ${v.outcome.message}`
      : v.message || `not back on the gait within ${pushed.push.recovery_steps} steps (${v.kind})`;
    $("push-verdict").textContent = `${body.impulse} N s at the ${pushed.push.at}, t = ${pushed.push.t_push.toFixed(3)} s: ${how}`;
    document.body.dataset.push = v.survived ? "recovered" : "fell";
    document.body.dataset.pushKind = v.kind;
    $("unpush").disabled = false;
    animate(pushed, pushed.push);
  } catch (error) {
    if (error.name === "AbortError" || error.kind === "superseded") return;
    $("push-verdict").textContent = error.message;
  } finally {
    if (controller === pushRun) pushRun = null;
  }
}

const CLASS_COLORS = { failed: "#d62728", neither: "#9e9e9e" };

// Converged cells in green, darker the more steps they took.
function cellColor(cell, steps) {
  if (cell.class !== "converged") return CLASS_COLORS[cell.class] || "#000";
  const shade = Math.round(200 - 140 * Math.min(1, cell.steps / Math.max(steps, 1)));
  return `rgb(40, ${shade}, 70)`;
}

async function basin() {
  if (!good) return;
  if (basinRun) basinRun.abort();
  const controller = new AbortController();
  basinRun = controller;
  let n;
  try {
    n = numberOf("basin-grid");
  } catch (error) {
    $("basin-status").textContent = error.message;
    return;
  }
  const body = { model: good.model, gait: gaitOf(good.design), grid: [n, n], client: client + "-basin" };
  const canvas = $("basin-map"), ctx = canvas.getContext("2d");
  let slice = null, drawn = 0, view = null;
  document.body.dataset.basinCells = "0";
  document.body.dataset.basin = "running";
  $("basin-status").textContent = "walking the starts...";
  const handle = (line) => {
    if (line.error) throw Object.assign(new Error(line.error.message), { kind: line.error.kind });
    if (line.started) {
      slice = line;
      const [[x0, x1], [y0, y1]] = line.ranges;
      view = plot(canvas, [{ x: [line.fixed_point[0]], y: [line.fixed_point[1]], color: "#000" }], { points: true, xr: [x0, x1], yr: [y0, y1] });
      $("basin-caption").textContent = `basin of attraction: ${line.axes[0]} across, ${line.axes[1]} up; green converged, red failed, grey neither`;
    } else if (line.cells) {
      const [[x0, x1], [y0, y1]] = slice.ranges;
      const w = (x1 - x0) / slice.grid[0], h = (y1 - y0) / slice.grid[1];
      for (const cell of line.cells) {
        ctx.fillStyle = cellColor(cell, slice.steps);
        const [px, py] = [view.X(cell.x - w / 2), view.Y(cell.y + h / 2)];
        ctx.fillRect(px, py, view.X(cell.x + w / 2) - px + 0.5, view.Y(cell.y - h / 2) - py + 0.5);
      }
      drawn += line.cells.length;
      document.body.dataset.basinCells = String(drawn);
      $("basin-status").textContent = `${drawn} of ${slice.grid[0] * slice.grid[1]} starts walked`;
    } else if (line.done) {
      const c = line.counts;
      ctx.fillStyle = "#000";
      ctx.fillRect(view.X(slice.fixed_point[0]) - 3, view.Y(slice.fixed_point[1]) - 3, 6, 6);
      $("basin-status").textContent = `${(100 * line.fraction).toFixed(1)} % converge (${c.converged} converged, ${c.failed} failed, ${c.neither} neither)`;
      document.body.dataset.basin = "done";
      document.body.dataset.basinFraction = String(line.fraction);
    }
  };
  try {
    const response = await fetch("/api/basin", {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body), signal: controller.signal,
    });
    if (!response.ok) {
      const json = await response.json().catch(() => null);
      throw new Error(json && json.error ? json.error.message : `/api/basin: HTTP ${response.status}`);
    }
    const reader = response.body.getReader();
    const decoder = new TextDecoder();
    let buffer = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buffer += decoder.decode(value, { stream: true });
      let end;
      while ((end = buffer.indexOf("\n")) >= 0) {
        const text = buffer.slice(0, end);
        buffer = buffer.slice(end + 1);
        if (text) handle(JSON.parse(text));
      }
    }
  } catch (error) {
    if (error.name === "AbortError" || error.kind === "superseded") return;
    $("basin-status").textContent = error.message;
    document.body.dataset.basin = "error";
  } finally {
    if (controller === basinRun) basinRun = null;
  }
}

// --- figures -----------------------------------------------------------------------------

function range(values) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (!(hi > lo)) { lo -= 1; hi += 1; }
  const pad = 0.05 * (hi - lo);
  return [lo - pad, hi + pad];
}

function plot(canvas, series, { square = false, points = false, xr = null, yr = null } = {}) {
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height, m = 34;
  ctx.clearRect(0, 0, w, h);
  const [x0, x1] = xr || range(series.flatMap((s) => s.x));
  const [y0, y1] = yr || range(series.flatMap((s) => s.y));
  let sx = (w - 2 * m) / (x1 - x0), sy = (h - 2 * m) / (y1 - y0);
  if (square) sx = sy = Math.min(sx, sy);
  const X = (x) => m + (x - x0) * sx, Y = (y) => h - m - (y - y0) * sy;
  ctx.strokeStyle = "#999";
  ctx.lineWidth = 1;
  ctx.strokeRect(m, m, w - 2 * m, h - 2 * m);
  ctx.fillStyle = "#444";
  ctx.font = "10px sans-serif";
  ctx.fillText(x0.toPrecision(3), m, h - m + 12);
  ctx.fillText(x1.toPrecision(3), w - m - 24, h - m + 12);
  ctx.fillText(y0.toPrecision(3), 2, h - m);
  ctx.fillText(y1.toPrecision(3), 2, m + 8);
  series.forEach((s, i) => {
    ctx.strokeStyle = ctx.fillStyle = s.color || COLORS[i % COLORS.length];
    ctx.beginPath();
    s.x.forEach((x, k) => {
      if (points) ctx.fillRect(X(x) - 2.5, Y(s.y[k]) - 2.5, 5, 5);
      else if (k === 0 || s.breaks && s.breaks[k]) ctx.moveTo(X(x), Y(s.y[k]));
      else ctx.lineTo(X(x), Y(s.y[k]));
    });
    if (!points) ctx.stroke();
  });
  return { X, Y, ctx };
}

function column(rows, i) {
  return rows.map((r) => r[i]);
}

function drawFigures(design, simulation) {
  const s = simulation.samples;
  // A new step starts a new line (the impact jumps).
  const breaks = s.step.map((k, i) => i > 0 && k !== s.step[i - 1]);
  plot($("zero-dynamics"), [{ x: s.theta || [], y: s.dtheta || [], breaks }]);
  const n = simulation.coordinates.length;
  plot($("full-order"), [...Array(n).keys()].map((i) => ({ x: column(s.q, i), y: column(s.dq, i), breaks })));
  const actuators = s.u.length ? s.u[0].length : 0;
  plot($("torques"), [...Array(actuators).keys()].map((i) => ({ x: s.t, y: column(s.u, i), breaks })));
  plot($("forces"), [0, 1].map((i) => ({ x: s.t, y: column(s.ground_force, i), breaks })));
  const eig = design.poincare_eigenvalues || [];
  const unit = plot($("eigenvalues"), [{ x: eig.map((e) => e[0]), y: eig.map((e) => e[1]), color: "#d62728" }],
    { square: true, points: true, xr: [-1.2, 1.2], yr: [-1.2, 1.2] });
  unit.ctx.strokeStyle = "#555";
  unit.ctx.beginPath();
  for (let k = 0; k <= 64; k++) {
    const a = (2 * Math.PI * k) / 64;
    const [px, py] = [unit.X(Math.cos(a)), unit.Y(Math.sin(a))];
    if (k === 0) unit.ctx.moveTo(px, py); else unit.ctx.lineTo(px, py);
  }
  unit.ctx.stroke();
  const body = $("margins").tBodies[0];
  body.replaceChildren();
  const margins = Object.entries(design.constraint_margins || {}).sort((a, b) => a[1] - b[1]).slice(0, 12);
  for (const [name, value] of margins) {
    const row = body.insertRow();
    row.insertCell().textContent = name;
    row.insertCell().textContent = value.toExponential(2);
    if (value < 1e-5) row.className = "active";
  }
}

// --- the walk ----------------------------------------------------------------------------

// Plays the frames in a loop; with `push`, an arrow at the hip for a moment around the push.
function animate(simulation, push = null) {
  if (animation) cancelAnimationFrame(animation);
  const frames = simulation.frames;
  if (!frames.length) return;
  const canvas = $("walk");
  const ctx = canvas.getContext("2d");
  const slope = simulation.slope || 0;
  const t0 = performance.now();
  const span = frames[frames.length - 1].t - frames[0].t || 1;
  const tick = (now) => {
    const t = frames[0].t + (((now - t0) / 1000) % span);
    let k = 0;
    while (k + 1 < frames.length && frames[k + 1].t <= t) k++;
    drawFrame(ctx, canvas, frames[k], slope);
    if (push && Math.abs(frames[k].t - push.t_push) < 0.12) drawPush(ctx, canvas, frames[k], slope, push.impulse);
    document.body.dataset.frame = String(k);
    animation = requestAnimationFrame(tick);
  };
  animation = requestAnimationFrame(tick);
}

function drawFrame(ctx, canvas, frame, slope) {
  // 1.76 m above the ground in view: RABBIT's and the three-link's torsos stay in the frame.
  const w = canvas.width, h = canvas.height, scale = h / 2.0;
  const hips = frame.limbs.map((l) => l.joint[0]);
  const camera = hips.reduce((a, b) => a + b, 0) / Math.max(hips.length, 1);
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.translate(w / 2, h * 0.88);
  // Positive slope is downhill in the walking direction: the ground falls to the right.
  ctx.rotate(slope);
  ctx.scale(scale, -scale);
  ctx.translate(-camera, 0);
  ctx.lineWidth = 2 / scale;
  ctx.strokeStyle = "#6b4f2a";
  ctx.beginPath();
  ctx.moveTo(camera - 4, 0);
  ctx.lineTo(camera + 4, 0);
  ctx.stroke();
  for (let x = Math.floor((camera - 4) * 10) / 10; x < camera + 4; x += 0.1) {
    ctx.beginPath();
    ctx.moveTo(x, 0);
    ctx.lineTo(x - 0.03, -0.04);
    ctx.stroke();
  }
  const colors = { Stance: "#1f77b4", Swing: "#d62728", Upper: "#222" };
  ctx.lineWidth = 5 / scale;
  for (const limb of frame.limbs) {
    ctx.strokeStyle = colors[limb.role] || "#222";
    for (const end of limb.ends) {
      ctx.beginPath();
      ctx.moveTo(limb.joint[0], limb.joint[1]);
      ctx.lineTo(end[0], end[1]);
      ctx.stroke();
    }
  }
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#444";
  ctx.font = "12px sans-serif";
  ctx.fillText(`t = ${frame.t.toFixed(2)} s`, 8, 16);
}

function drawPush(ctx, canvas, frame, slope, impulse) {
  const w = canvas.width, h = canvas.height, scale = h / 2.0;
  const hips = frame.limbs.map((l) => l.joint[0]);
  const camera = hips.reduce((a, b) => a + b, 0) / Math.max(hips.length, 1);
  // The stance leg's joint is its foot; the torso (else the swing leg) hangs from the hip.
  const other = frame.limbs.find((l) => l.role === "Upper") || frame.limbs.find((l) => l.role === "Swing");
  const hip = other ? other.joint : frame.limbs[0].ends[0];
  // The frame's coordinates are along the ground; the push is along the world's horizontal.
  const [x, y] = [(hip[0] - camera) * scale, -hip[1] * scale];
  const [c, s] = [Math.cos(slope), Math.sin(slope)];
  const [px, py] = [w / 2 + c * x - s * y, h * 0.88 + s * x + c * y];
  const direction = Math.sign(impulse) || 1;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.strokeStyle = ctx.fillStyle = "#ff7f0e";
  ctx.lineWidth = 4;
  ctx.beginPath();
  ctx.moveTo(px - direction * 70, py);
  ctx.lineTo(px - direction * 12, py);
  ctx.stroke();
  ctx.beginPath();
  ctx.moveTo(px - direction * 4, py);
  ctx.lineTo(px - direction * 18, py - 9);
  ctx.lineTo(px - direction * 18, py + 9);
  ctx.fill();
}

// --- downloads ---------------------------------------------------------------------------

function download(name, blob) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

function trajectoryCsv(simulation) {
  const s = simulation.samples, names = simulation.coordinates;
  const actuators = s.u.length ? s.u[0].length : 0;
  const header = ["t", ...names, ...names.map((c) => "d" + c), ...[...Array(actuators).keys()].map((i) => "u" + (i + 1)), "F_t", "F_n", "step"];
  const lines = s.t.map((t, k) => [t, ...s.q[k], ...s.dq[k], ...s.u[k], ...s.ground_force[k], s.step[k]].join(","));
  return [header.join(","), ...lines].join("\n") + "\n";
}

function setup() {
  for (const key of KEYS) {
    $(key + "-range").addEventListener("input", () => { $(key).value = $(key + "-range").value; schedule(); });
    $(key).addEventListener("input", () => {
      if (Number.isFinite($(key).valueAsNumber)) $(key + "-range").value = $(key).value;
      schedule();
    });
  }
  $("model").addEventListener("change", selectModel);
  $("search-gains").addEventListener("change", () => { gainsEnabled(); schedule(); });
  $("download-gait").addEventListener("click", () => {
    download(`${good.model}_gait.json`, new Blob([JSON.stringify(gaitOf(good.design), null, 2) + "\n"], { type: "application/json" }));
  });
  $("push").addEventListener("click", push);
  $("unpush").addEventListener("click", () => {
    $("unpush").disabled = true;
    delete document.body.dataset.push;
    $("push-verdict").textContent = "";
    animate(good.simulation);
  });
  $("basin").addEventListener("click", basin);
  $("download-csv").addEventListener("click", () => download(`${good.model}_trajectory.csv`, new Blob([trajectoryCsv(good.simulation)], { type: "text/csv" })));
  $("download-figures").addEventListener("click", () => {
    for (const id of ["walk", "zero-dynamics", "full-order", "eigenvalues", "torques", "forces", "basin-map"]) {
      $(id).toBlob((blob) => download(`${good.model}_${id}.png`, blob));
    }
  });
  gainsEnabled();
  api("/api/models").then(({ models: all }) => {
    models = all.filter((m) => m.hzd && m.problem);
    for (const m of models) $("model").add(new Option(`${m.name} (${m.origin === "file" ? "model file" : "built in"})`, m.name));
    if (!models.length) { setState("error", "no robot with a design problem"); return; }
    $("model").value = models.some((m) => m.name === "three_link") ? "three_link" : models[0].name;
    selectModel();
  }).catch((error) => { showError(error.message); setState("error", "cannot list the robots"); });
}

setup();
