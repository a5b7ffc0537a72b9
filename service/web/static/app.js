// opsynth operator client: a plain ES module over the REST API; Chart.js is served by opsynth.

const $ = (sel) => document.querySelector(sel);
const FINISHED = new Set(["done", "failed", "cancelled"]);
const STAGES = ["queued", "planning", "training", "extracting", "done"];
const RUNS = ["proposed", "pid", "oracle"];
const RUN_STYLE = {
  proposed: { label: "Procedure", color: "#0b5cad", width: 3.5, dash: [] },
  pid: { label: "PID alone", color: "#6a2c91", width: 2.5, dash: [9, 5] },
  oracle: { label: "Oracle (best possible)", color: "#17692c", width: 2.5, dash: [3, 3] },
};
// one colour per candidate plan on the training curve
const CANDIDATE_COLORS = ["#0b5cad", "#6a2c91", "#8a4b00", "#00606b"];
const LIMIT_STYLE = {
  normal: { label: "Normal", color: "#111418", dash: [2, 3], width: 1.5 },
  alarm: { label: "Alarm", color: "#b35c00", dash: [12, 5], width: 2 },
  trip: { label: "Trip", color: "#c1121f", dash: [4, 3], width: 2.5 },
};
const TOKEN_KEY = "opsynth-token";

const state = {
  scenarios: [],
  signals: {},
  current: null, // id of the procedure on screen
  openSeq: 0, // guards against an older openProcedure finishing after a newer one
  source: null,
  lastSeq: 0,
  live: null, // {id, budget, stopAt, segment, lastTimesteps} while a run is followed
  curve: null,
  trend: null,
  historyTimer: null,
};

// ----- small helpers ----------------------------------------------------------------------
function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v === true ? "" : v);
  }
  node.append(...flat(children));
  return node;
}

const flat = (children) => children.flat(Infinity).filter((c) => c !== null && c !== undefined && c !== false);

// Replace a node's children; arrays (of arrays) are flattened, null/undefined/false skipped.
function fill(node, ...children) {
  node.replaceChildren(...flat(children));
  return node;
}

const sig4 = new Intl.NumberFormat("en-US", { maximumSignificantDigits: 4 });
const sig4signed = new Intl.NumberFormat("en-US", { maximumSignificantDigits: 4, signDisplay: "exceptZero" });
const int = new Intl.NumberFormat("en-US", { maximumFractionDigits: 0 });
const finite = (v) => v !== null && v !== undefined && Number.isFinite(Number(v));
const num = (v) => (finite(v) ? sig4.format(Number(v)) : "—");
const signed = (v) => (finite(v) ? sig4signed.format(Number(v)) : "—");
const fixed = (v, d) => (finite(v) ? Number(v).toFixed(d) : "—");
const pct = (v) => (finite(v) ? `${Math.round(Number(v) * 100)} %` : "—");
// Decimals that resolve a thousandth of the signal's range (0.001 MPaG, 0.1 %, 0.1 kmol/h).
function decimalsFor(tag) {
  const s = state.signals[tag];
  if (!s || !finite(s.lo) || !finite(s.hi) || s.hi <= s.lo) return null;
  return Math.min(6, Math.max(0, Math.ceil(3 - Math.log10(s.hi - s.lo))));
}
const valueOf = (tag, v) => {
  const d = decimalsFor(tag);
  return d === null ? num(v) : fixed(v, d);
};
const changeOf = (tag, v) => {
  const d = decimalsFor(tag);
  if (d === null || !finite(v)) return signed(v);
  const text = Number(v).toFixed(d);
  return Number(text) > 0 ? `+${text}` : Number(text) === 0 ? `±${Number(0).toFixed(d)}` : text;
};
const short = (id) => String(id).slice(0, 8);
const words = (s) => String(s || "").replaceAll("_", " ");

function token() {
  return sessionStorage.getItem(TOKEN_KEY) || "";
}

class ApiError extends Error {
  constructor(message, status, detail) {
    super(message);
    this.status = status;
    this.detail = detail;
  }
}

async function api(method, path, body) {
  const init = { method, headers: { Accept: "application/json" } };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  if (method !== "GET" && token()) init.headers.Authorization = `Bearer ${token()}`;
  let resp;
  try {
    resp = await fetch(path, init);
  } catch (err) {
    throw new ApiError(`cannot reach the service (${err.message})`, 0, null);
  }
  const data = await resp.json().catch(() => null);
  if (!resp.ok) {
    const detail = data?.detail;
    const message = typeof detail === "string" ? detail : `HTTP ${resp.status} ${resp.statusText}`;
    throw new ApiError(message, resp.status, detail);
  }
  return data;
}

function notice(text) {
  const n = $("#notice");
  n.textContent = text || "";
  n.hidden = !text;
}

const hasChart = () => typeof window.Chart === "function";

function setupCharts() {
  if (!hasChart()) {
    notice("The chart library is not installed on this server (run `npm ci --prefix service/web`, "
      + "which `make serve` does); tables and explanations still work.");
    return;
  }
  const d = window.Chart.defaults;
  d.font.size = 15;
  d.font.family = getComputedStyle(document.body).fontFamily;
  d.color = "#111418";
  d.borderColor = "#c9d1d9";
  d.animation = false;
  d.maintainAspectRatio = false;
  // legend keys drawn as a short line with the dataset's own dash pattern (a flat, unfilled box)
  const labels = d.plugins.legend.labels;
  const standard = labels.generateLabels;
  labels.boxWidth = 44;
  labels.boxHeight = 2;
  labels.padding = 14;
  labels.generateLabels = (chart) => standard(chart).map((item) => ({ ...item, fillStyle: "rgba(0,0,0,0)" }));
  d.plugins.tooltip.callbacks.labelColor = (item) => ({ borderColor: item.dataset.borderColor, backgroundColor: item.dataset.borderColor });
  d.plugins.tooltip.titleFont = { size: 15 };
  d.plugins.tooltip.bodyFont = { size: 15 };
}

function makeChart(canvas, config) {
  if (!hasChart()) return null;
  const old = window.Chart.getChart(canvas);
  if (old) old.destroy();
  return new window.Chart(canvas, config);
}

// ----- request form -----------------------------------------------------------------------
function currentScenario() {
  return state.scenarios.find((s) => s.name === $("#scenario").value);
}

function renderParams() {
  const sc = currentScenario();
  $("#scenario-description").textContent = sc ? sc.description : "";
  const box = $("#param-fields");
  fill(box, ...(sc ? sc.params : []).map((p) => {
    const id = `param-${p.name}`;
    return el("div", { class: "param" },
      el("label", { for: id, text: `${p.name} (${num(p.min)}–${num(p.max)} ${p.unit})` }),
      el("input", { id, name: p.name, type: "number", step: "any", inputmode: "decimal", value: p.default,
        min: p.min, max: p.max, "data-param": p.name, "aria-describedby": `hint-${id} error-${id}` }),
      el("p", { class: "hint", id: `hint-${id}`, text: p.description }),
      el("p", { class: "field-error", id: `error-${id}`, role: "alert" }));
  }));
  $("#params").hidden = !sc || sc.params.length === 0;
}

function clearErrors() {
  document.querySelectorAll(".field-error").forEach((n) => (n.textContent = ""));
  document.querySelectorAll("[aria-invalid]").forEach((n) => n.removeAttribute("aria-invalid"));
}

function showFieldError(input, message) {
  const fold = input.closest("details");
  if (fold) fold.open = true;
  input.setAttribute("aria-invalid", "true");
  const box = document.getElementById(`error-${input.id}`);
  box.textContent = box.textContent ? `${box.textContent} ${message}` : message;
}

const TRAINING_FIELDS = { timesteps: "timesteps", seed: "seed", candidates: "candidates", reuse: "reuse", ranges: "family" };

function paramInput(name) {
  return name ? document.querySelector(`[data-param="${CSS.escape(String(name))}"]`) : null;
}

// The form field a 422 entry names: its loc (without "body") and, for the scenario's own
// validator, the parameter named in the message.
function fieldFor(loc, msg) {
  const [head, sub, leaf] = loc;
  if (head === "scenario") {
    if (sub === "params") return paramInput(leaf) || $("#params");
    if (sub === "name") return $("#scenario");
    const named = msg.match(/parameter '([^']+)'/);
    if (named) return paramInput(named[1]) || $("#params");
    return $("#scenario");
  }
  if (head === "knowledge_base") return $("#knowledge-base");
  if (head === "training" && TRAINING_FIELDS[sub]) return document.getElementById(TRAINING_FIELDS[sub]);
  if (head === undefined && msg.startsWith("training.ranges")) return $("#family");
  return null;
}

function showServerErrors(err) {
  if (err.status === 401) {
    $("#token-box").hidden = false;
    showFieldError($("#token"), err.message);
    $("#token").focus();
    return;
  }
  if (!Array.isArray(err.detail)) {
    $("#error-form").textContent = err.status ? `The service refused: ${err.message}` : `Cannot send: ${err.message}`;
    return;
  }
  let first = null;
  for (const d of err.detail) {
    const loc = (d.loc || []).filter((x) => x !== "body");
    const msg = String(d.msg || "invalid").replace(/^Value error, /, "");
    const field = fieldFor(loc, msg);
    if (field) {
      showFieldError(field, msg);
      first = first || field;
    } else {
      const box = $("#error-form");
      box.textContent = `${box.textContent ? `${box.textContent} ` : ""}${loc.join(".") || "request"}: ${msg}`;
    }
  }
  if (first && first.focus && first.tagName !== "FIELDSET") first.focus();
}

function numberOrNull(value) {
  return value === "" ? null : Number(value);
}

function requestBody() {
  const params = {};
  for (const input of document.querySelectorAll("[data-param]")) params[input.dataset.param] = numberOrNull(input.value);
  const training = {
    timesteps: numberOrNull($("#timesteps").value),
    seed: numberOrNull($("#seed").value),
    candidates: numberOrNull($("#candidates").value),
    reuse: $("#reuse").checked,
  };
  if ($("#family").checked) {
    const sc = state.scenarios.find((x) => x.name === $("#scenario").value);
    training.ranges = Object.fromEntries((sc?.params || []).map((p) => [p.name, [p.min, p.max]]));
  }
  return {
    scenario: { name: $("#scenario").value, params },
    knowledge_base: $("#knowledge-base").value,
    training,
  };
}

async function submitRequest(ev) {
  ev.preventDefault();
  clearErrors();
  if (!$("#token-box").hidden) sessionStorage.setItem(TOKEN_KEY, $("#token").value.trim());
  const submit = $("#submit");
  submit.disabled = true;
  submit.textContent = "Sending…";
  try {
    const accepted = await api("POST", "/synthesize", requestBody());
    await loadHistory();
    select(accepted.id);
  } catch (err) {
    showServerErrors(err);
  } finally {
    submit.disabled = false;
    submit.textContent = "Synthesize procedure";
  }
}

// ----- history ----------------------------------------------------------------------------
function describeScenario(sc) {
  if (!sc) return "?";
  const params = Object.entries(sc.params || {}).map(([k, v]) => `${k} ${v}`).join(", ");
  return params ? `${sc.name} (${params})` : sc.name;
}

async function loadHistory() {
  clearTimeout(state.historyTimer);
  let items;
  try {
    items = await api("GET", "/procedures?limit=50");
  } catch (err) {
    notice(`History unavailable: ${err.message}`);
    return;
  }
  $("#history-empty").hidden = items.length > 0;
  fill($("#history"), ...items.map((p) => el("li", {},
    el("button", { type: "button", class: "history-item", "data-id": p.id,
      "aria-current": p.id === state.current ? "true" : null, onclick: () => select(p.id) },
    el("span", { class: "history-line" },
      el("span", { class: `badge ${p.status}`, text: p.status }),
      el("span", { class: "history-scenario", text: describeScenario(p.scenario) })),
    el("span", { class: "history-when", text: `${new Date(p.created_at).toLocaleString()} · ${short(p.id)}` }),
    p.error ? el("span", { class: "history-error", text: p.error }) : null))));
  // a run started elsewhere (CLI, another operator) shows up and changes state on its own
  if (items.some((p) => !FINISHED.has(p.status))) state.historyTimer = setTimeout(loadHistory, 3000);
}

function markCurrentInHistory() {
  document.querySelectorAll("#history button").forEach((b) => {
    if (b.dataset.id === state.current) b.setAttribute("aria-current", "true");
    else b.removeAttribute("aria-current");
  });
}

// Open a procedure through the address (so reload and back keep it).
function select(id) {
  if (location.hash === `#${id}`) openProcedure(id);
  else location.hash = id;
  // one column (tablet): the procedure is below the form and the history; bring it up
  if (window.matchMedia("(max-width: 960px)").matches) $("#content").scrollIntoView({ block: "start" });
}

// ----- progress ---------------------------------------------------------------------------
function setStage(stage, outcome) {
  const at = STAGES.indexOf(stage);
  document.querySelectorAll("#stages li").forEach((li) => {
    const i = STAGES.indexOf(li.dataset.stage);
    li.className = i === at ? (outcome === "failed" ? "failed" : "current") : i < at ? "past" : "";
    if (i === at) li.setAttribute("aria-current", "step");
    else li.removeAttribute("aria-current");
  });
  $("#stages").dataset.stage = stage;
}

function curveChart() {
  state.curve = makeChart($("#curve-chart"), {
    type: "line",
    data: { datasets: [] },
    options: {
      parsing: false,
      interaction: { mode: "nearest", intersect: false },
      scales: {
        x: { type: "linear", min: 0, title: { display: true, text: "training timesteps" } },
        y: { title: { display: true, text: "episode reward" }, suggestedMin: 0 },
      },
    },
  });
}

// A candidate plan's series on the training curve (one per plan trained; usually one).
function newSegment(elements) {
  const live = state.live;
  const index = live.segments.length;
  const color = CANDIDATE_COLORS[index % CANDIDATE_COLORS.length];
  const prefix = index === 0 && !live.many ? "" : `Plan ${index + 1}${elements ? ` (${elements.join(", ")})` : ""}: `;
  const seg = { index, elements, oracle: null, mean: [], eval: [], oracleLine: [] };
  live.segments.push(seg);
  live.lastTimesteps = null; // a new plan's training counts from 0 again
  const c = state.curve;
  if (c) {
    c.data.datasets.push(
      { label: `${prefix}episode reward (mean)`, data: seg.mean, borderColor: color, backgroundColor: color, borderWidth: 3, pointRadius: 3 },
      { label: `${prefix}evaluation reward`, data: seg.eval, borderColor: color, backgroundColor: color, borderWidth: 2, borderDash: [4, 3], pointRadius: 4, pointStyle: "rectRot" },
      { label: `${prefix}oracle (best possible)`, data: seg.oracleLine, borderColor: index === 0 ? RUN_STYLE.oracle.color : color, backgroundColor: "transparent", borderWidth: 2.5, borderDash: [10, 5], pointRadius: 0 },
    );
  }
  return seg;
}

function drawOracleLine(seg) {
  if (seg.oracle === null) return;
  const xmax = Math.max(state.live.budget || 1, ...seg.mean.map((p) => p.x), ...seg.eval.map((p) => p.x));
  seg.oracleLine.splice(0, seg.oracleLine.length, { x: 0, y: seg.oracle }, { x: xmax, y: seg.oracle });
}

function progressText(text) {
  $("#progress-text").textContent = text;
}

function onStatus(status) {
  if (status === "failed" || status === "cancelled") {
    setStage($("#stages").dataset.stage || "planning", "failed");
    return;
  }
  setStage(status);
  if (status === "queued") progressText("Waiting for a free worker");
  if (status === "planning") progressText("Planning: reading the plant, diagnosing the cause, choosing the elements to move");
  if (status === "training") progressText("Training: computing the oracle (the best possible response) first");
  if (status === "done") {
    $("#train-progress").hidden = true;
    progressText(state.live?.segments.length ? "Trained; procedure extracted" : "Procedure ready");
  }
}

function onProgress(data) {
  const live = state.live;
  if (!live) return;
  if (data.stage) setStage(data.stage);
  if (data.oracle_reward !== undefined) {
    const seg = newSegment(data.elements);
    seg.oracle = Number(data.oracle_reward);
    drawOracleLine(seg);
    if (live.following) setStage("training");
    progressText(`Oracle reward ${fixed(seg.oracle, 2)}; training PPO${data.elements ? ` on ${data.elements.join(", ")}` : ""}`);
  }
  if (data.timesteps !== undefined) {
    const seg = live.segments[live.segments.length - 1] || newSegment(null);
    const x = Number(data.timesteps);
    const repeated = live.lastTimesteps === x;
    if (!repeated) {
      if (finite(data.episode_reward_mean)) seg.mean.push({ x, y: Number(data.episode_reward_mean) });
      if (finite(data.eval_reward)) seg.eval.push({ x, y: Number(data.eval_reward) });
    }
    live.lastTimesteps = x;
    $("#curve-box").hidden = false;
    drawOracleLine(seg);
    const bar = $("#train-progress");
    if (live.budget) {
      bar.hidden = !live.following;
      bar.value = Math.min(1, x / live.budget);
    }
    const reachedStop = seg.oracle !== null && finite(data.eval_reward) && Number(data.eval_reward) >= live.stopAt * seg.oracle;
    if (live.following && (repeated || (live.budget && x >= live.budget) || reachedStop)) {
      setStage("extracting");
      progressText(`Trained ${int.format(x)} steps; extracting the procedure and simulating it against PID and the oracle`);
    } else {
      progressText(`Training: ${int.format(x)} of ${int.format(live.budget)} steps · mean episode reward `
        + `${fixed(data.episode_reward_mean, 2)}${seg.oracle !== null ? ` (oracle ${fixed(seg.oracle, 2)})` : ""}`
        + `${finite(data.elapsed_s) ? ` · ${fixed(data.elapsed_s, 1)} s` : ""}`);
    }
  }
  if (state.curve) state.curve.update();
}

function closeSource() {
  if (state.source) state.source.close();
  state.source = null;
}

// Follow the procedure's event stream. A finished procedure's stream replays its events and
// ends at once (that fills the training curve); a running one ends when the run does.
function follow(p, following) {
  closeSource();
  const id = p.id;
  const t = p.request?.training || {};
  state.live = { id, following, budget: t.timesteps || 0, stopAt: t.stop_at ?? 0.99, segments: [], lastTimesteps: null,
    many: (t.candidates || 1) > 1 };
  state.lastSeq = 0;
  delete $("#progress-panel").dataset.replayed;
  curveChart();
  const source = new EventSource(`/procedures/${encodeURIComponent(id)}/events`);
  state.source = source;
  const fresh = (ev) => {
    const e = JSON.parse(ev.data);
    // the server replays from the start after a reconnect: skip what was seen
    if (e.seq <= state.lastSeq || state.current !== id) return null;
    state.lastSeq = e.seq;
    return e;
  };
  source.addEventListener("status", (ev) => {
    const e = fresh(ev);
    if (!e) return;
    if (STAGES.includes(e.data.status) && e.data.status !== "done") state.live.lastStage = e.data.status;
    if (following) onStatus(e.data.status);
  });
  source.addEventListener("progress", (ev) => {
    const e = fresh(ev);
    if (e) onProgress(e.data);
  });
  source.addEventListener("end", () => {
    source.close();
    if (state.source === source) state.source = null;
    if (state.current !== id) return;
    if (!following) summarizeTraining(p);
    if (following) {
      loadHistory();
      openProcedure(id, { replayed: true });
    }
    // the stream of this procedure has ended and what it brought is drawn (a hook for tests)
    $("#progress-panel").dataset.replayed = id;
  });
  source.onerror = () => {
    if (state.current !== id || state.source !== source) return;
    if (following) progressText("Connection to the service lost; retrying…");
    if (source.readyState === EventSource.CLOSED) {
      // the browser gave up (e.g. the server answered with an error): poll once in a while
      setTimeout(() => state.current === id && openProcedure(id), 3000);
    }
  };
}

// After a replay: what the training did, in one line; a failed run marks where it stopped.
function summarizeTraining(p) {
  const live = state.live;
  const segs = live.segments.filter((s) => s.mean.length || s.eval.length);
  $("#curve-box").hidden = segs.length === 0;
  if (p.status !== "done") {
    setStage(live.lastStage || "planning", "failed");
    progressText(`Stopped while ${words(live.lastStage || "planning")}.`);
    return;
  }
  if (!segs.length) {
    progressText(p.reused ? "No training: a stored policy answered." : "No training was needed or recorded.");
    return;
  }
  if (segs.length > 1) {
    progressText(`Trained ${segs.length} candidate plans one after the other; their scores are under “Candidate plans trained”.`);
    return;
  }
  const last = segs[0];
  const mean = last.mean[last.mean.length - 1];
  progressText(`Trained ${int.format(live.lastTimesteps || 0)} steps`
    + `${mean ? `; final mean episode reward ${fixed(mean.y, 2)}` : ""}${last.oracle !== null ? ` (oracle ${fixed(last.oracle, 2)})` : ""}.`);
}

// ----- result -----------------------------------------------------------------------------
function show(...sections) {
  for (const s of ["#empty", "#progress-panel", "#failure-panel", "#result"]) $(s).hidden = !sections.includes(s);
}

async function openProcedure(id, { replayed = false } = {}) {
  const seq = ++state.openSeq;
  state.current = id;
  markCurrentInHistory();
  notice("");
  // #content[data-shown] names the procedure once everything about it is on screen
  const content = $("#content");
  delete content.dataset.shown;
  const shown = () => {
    if (seq === state.openSeq) content.dataset.shown = id;
  };
  let p;
  try {
    p = await api("GET", `/procedures/${encodeURIComponent(id)}`);
  } catch (err) {
    if (seq !== state.openSeq) return;
    closeSource();
    show("#failure-panel");
    $("#failure-title").textContent = "Cannot open this procedure";
    $("#failure-text").textContent = err.message;
    fill($("#failure-details"));
    shown();
    return;
  }
  if (seq !== state.openSeq) return;
  $("#procedure-id").textContent = short(id);
  const panel = $("#progress-panel");
  if (!FINISHED.has(p.status)) {
    show("#progress-panel");
    panel.classList.remove("after");
    $("#progress-title").textContent = "Working on it";
    $("#cancel").hidden = false;
    $("#train-progress").hidden = true;
    $("#curve-box").hidden = false;
    setStage(p.status);
    onStatus(p.status);
    follow(p, true);
    return;
  }
  $("#cancel").hidden = true;
  $("#train-progress").hidden = true;
  panel.classList.add("after");
  $("#progress-title").textContent = p.status === "done" ? "How it was trained" : "Where it stopped";
  if (replayed) {
    summarizeTraining(p);
  } else {
    setStage(p.status === "done" ? "done" : "planning", p.status === "done" ? undefined : "failed");
    progressText("");
    $("#curve-box").hidden = true; // shown by the first training point the replay brings
    follow(p, false);
  }
  if (p.status !== "done") {
    show("#failure-panel", "#progress-panel");
    await renderFailure(p, seq);
    shown();
    return;
  }
  setStage("done");
  show("#result", "#progress-panel");
  renderResult(p);
  try {
    const explanation = await api("GET", `/procedures/${encodeURIComponent(id)}/explanation`);
    if (seq === state.openSeq) renderExplanation(p, explanation);
  } catch (err) {
    if (seq === state.openSeq) fill($("#diagnosis"), el("p", { class: "error", text: `Explanation unavailable: ${err.message}` }));
  }
  shown();
}

async function renderFailure(p, seq) {
  $("#failure-title").textContent = p.status === "cancelled" ? "Cancelled" : "No procedure";
  $("#failure-text").textContent = p.error || `${p.status}, no reason recorded`;
  const box = $("#failure-details");
  fill(box);
  const e = await api("GET", `/procedures/${encodeURIComponent(p.id)}/explanation`).catch(() => null);
  if (!e || seq !== state.openSeq) return;
  const kb = p.request?.knowledge_base || "vam-feed";
  const planning = e.planning || {};
  const parts = [];
  if (planning.stage) parts.push(el("p", {}, el("strong", { text: "Stopped at: " }), `${words(planning.stage)}`));
  if (planning.core?.length) {
    parts.push(el("h3", { text: "These conditions cannot all hold" }),
      el("ul", {}, planning.core.map((c) => el("li", { text: c }))));
  }
  if (e.observations) parts.push(observationsBlock(e.observations));
  const diag = planning.details?.diagnosis || [];
  if (diag.length) parts.push(el("h3", { text: "Diagnosis" }), diagnosisBlock(kb, diag));
  fill(box, ...parts);
}

function signalLabel(tag) {
  const s = state.signals[tag];
  return s ? `${tag}: ${s.description}${s.unit ? ` [${s.unit}]` : ""}` : tag;
}

function trendTags(p) {
  const traj = p.procedure?.trajectories || {};
  const first = traj.proposed || traj.pid;
  return first ? Object.keys(first.signals) : [];
}

// Horizontal reference lines; lo and hi limits share one dataset (a gap between the two).
function limitDataset(kind, values, t1) {
  const style = LIMIT_STYLE[kind];
  const data = [];
  for (const y of values) {
    if (data.length) data.push({ x: t1, y: null });
    data.push({ x: 0, y }, { x: t1, y });
  }
  return { label: `${style.label} ${values.map(num).join(" / ")}`, data, borderColor: style.color, backgroundColor: style.color,
    borderWidth: style.width, borderDash: style.dash, pointRadius: 0, spanGaps: false, opsynthLimit: kind, opsynthValues: values };
}

function renderTrend(p, tag) {
  const traj = p.procedure?.trajectories || {};
  const sig = state.signals[tag] || {};
  const datasets = [];
  for (const run of RUNS) {
    const t = traj[run];
    if (!t || !t.signals[tag]) continue;
    const style = RUN_STYLE[run];
    datasets.push({ label: style.label, data: t.t_min.map((x, i) => ({ x, y: t.signals[tag][i] })), opsynthRun: run,
      borderColor: style.color, backgroundColor: style.color, borderWidth: style.width, borderDash: style.dash, pointRadius: 0 });
  }
  const t1 = Math.max(1, ...datasets.flatMap((d) => d.data.map((q) => q.x)));
  if (finite(sig.normal)) datasets.push(limitDataset("normal", [sig.normal], t1));
  for (const kind of ["alarm", "trip"]) {
    const values = [sig[`${kind}_lo`], sig[`${kind}_hi`]].filter(finite);
    if (values.length) datasets.push(limitDataset(kind, values, t1));
  }
  const unit = sig.unit ? ` [${sig.unit}]` : "";
  const startMin = p.procedure?.scenario?.params?.start_min;
  $("#trend-caption").textContent = `${sig.description || tag}, simulated for the ${num(t1)} minutes from the procedure start`
    + `${finite(startMin) ? ` (${num(startMin)} min after the onset of the malfunction)` : ""}; PID alone keeps every set point at normal.`;
  state.trend = makeChart($("#trend-chart"), {
    type: "line",
    data: { datasets },
    options: {
      parsing: false,
      interaction: { mode: "nearest", axis: "x", intersect: false },
      scales: {
        x: { type: "linear", min: 0, max: t1, title: { display: true, text: "minutes after the procedure start" } },
        y: { title: { display: true, text: `${tag}${unit}` } },
      },
      plugins: {
        legend: { position: "top" },
        tooltip: { filter: (item) => item.dataset.opsynthRun !== undefined,
          callbacks: { title: (items) => `t+${items[0]?.parsed.x} min`, label: (item) => `${item.dataset.label}: ${num(item.parsed.y)}${sig.unit ? ` ${sig.unit}` : ""}` } },
      },
    },
  });
}

function renderViolations(p) {
  const list = p.procedure?.limit_check?.violations || [];
  fill($("#limit-violations"), ...list.map((v) => el("li", { class: v.run === "proposed" ? "bad" : "" },
    el("strong", { text: `${RUN_STYLE[v.run]?.label || v.run}` }),
    ` crosses ${v.tag} ${words(v.kind)} ${num(v.limit)} at t+${num(v.t_min)} min (worst ${num(v.worst)}).`)));
}

function renderSteps(p) {
  const steps = p.procedure?.steps || [];
  $("#procedure-note").textContent = p.procedure?.note
    || `${steps.length} step${steps.length === 1 ? "" : "s"}; minutes count from the procedure start (t+0).`;
  fill($("#steps tbody"), ...steps.map((s) => el("tr", {},
    el("td", { text: `t+${s.t_min} min` }),
    el("td", { class: "mono", text: s.element }),
    el("td", { text: `${valueOf(s.element, s.value)} ${s.unit || ""}`.trim() }),
    el("td", { text: `${changeOf(s.element, s.change)} ${s.unit || ""}`.trim() }))));
}

function marginText(k) {
  if (!finite(k.limit_margin)) return "—";
  const where = k.limit_margin_tag ? ` to ${k.limit_margin_tag} ${words(k.limit_margin_kind)}` : "";
  return Number(k.limit_margin) < 0 ? `${pct(k.limit_margin)}: crossed${where}` : `${pct(k.limit_margin)}${where}`;
}

function renderKpis(p) {
  const k = p.kpis || {};
  const unit = state.signals[p.procedure?.objective?.target]?.unit || "";
  const episode = (run) => (p.procedure?.trajectories?.[run]?.reward?.per_step || []).length || 30;
  fill($("#kpis tbody"), ...RUNS.map((r) => {
    const row = k[r];
    if (!row) return el("tr", {}, el("th", { scope: "row", text: RUN_STYLE[r].label }), el("td", { colspan: 4, text: "not computed for this procedure" }));
    return el("tr", { "data-run": r },
      el("th", { scope: "row", text: RUN_STYLE[r].label }),
      el("td", { text: `${fixed(row.reward, 2)} of ${episode(r)}` }),
      el("td", { text: row.settle_min === null || row.settle_min === undefined ? "not settled" : `t+${row.settle_min} min` }),
      el("td", { text: `${num(row.peak_deviation)} ${unit}`.trim() }),
      el("td", { class: finite(row.limit_margin) && row.limit_margin < 0 ? "bad" : "", text: `${marginText(row)}${row.tripped ? " · TRIPPED" : ""}` }));
  }));
}

function renderReused(p) {
  const box = $("#reused-note");
  const r = p.reused;
  if (!r) {
    box.hidden = true;
    return;
  }
  const parts = ["Reused policy: this procedure comes from a policy trained earlier, not from a new training run."];
  if (typeof r === "object") {
    const ranges = Object.entries(r.ranges || {}).map(([k, [lo, hi]]) => `${k} ${num(lo)}–${num(hi)}`).join(", ");
    if (ranges) parts.push(`It was trained for ${ranges}.`);
  }
  fill(box, el("strong", { text: parts[0] }), " ", parts.slice(1).join(" "),
    typeof r === "object" && r.trained_by
      ? el("span", {}, " Trained by ", el("a", { href: `#${r.trained_by}`, text: `procedure ${short(r.trained_by)}` }), ".")
      : null);
  box.hidden = false;
}

function renderResult(p) {
  renderReused(p);
  const select = $("#trend-tag");
  const tags = trendTags(p);
  const target = p.procedure?.objective?.target || "PC130.PV";
  select.replaceChildren(...tags.map((t) => el("option", { value: t, text: signalLabel(t) })));
  select.value = tags.includes(target) ? target : tags[0];
  select.onchange = () => renderTrend(p, select.value);
  if (tags.length) renderTrend(p, select.value);
  renderViolations(p);
  renderSteps(p);
  renderKpis(p);
  $("#export-json").onclick = () => download(`${exportName(p)}.json`, "application/json", procedureJSON(p));
  $("#export-csv").onclick = () => download(`${exportName(p)}.csv`, "text/csv", procedureCSV(p));
  $("#print").onclick = () => window.print();
}

// ----- export -----------------------------------------------------------------------------
function exportName(p) {
  return `procedure-${p.request?.scenario?.name || "scenario"}-${short(p.id)}`;
}

function csvField(v) {
  const s = v === null || v === undefined ? "" : String(v);
  return /[",\r\n]/.test(s) ? `"${s.replaceAll('"', '""')}"` : s;
}

export function procedureCSV(p) {
  const rows = [["t_min", "element", "value", "unit", "change"]];
  for (const s of p.procedure?.steps || []) rows.push([s.t_min, s.element, s.value, s.unit || "", s.change]);
  return `${rows.map((r) => r.map(csvField).join(",")).join("\r\n")}\r\n`;
}

export function procedureJSON(p) {
  const proc = p.procedure || {};
  return JSON.stringify({
    id: p.id,
    created_at: p.created_at,
    scenario: proc.scenario || p.request?.scenario,
    knowledge_base: p.request?.knowledge_base,
    objective: proc.objective,
    elements: proc.elements,
    steps: proc.steps || [],
    kpis: p.kpis,
    limit_check: proc.limit_check,
    reused: p.reused ?? null,
    candidates: p.candidates ?? null,
  }, null, 2);
}

function download(name, type, text) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = el("a", { href: url, download: name, hidden: true });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

// ----- explanation ------------------------------------------------------------------------
function citationBlock(kb, c) {
  const href = `/knowledge-bases/${encodeURIComponent(kb)}/documents/${encodeURIComponent(c.document)}#${encodeURIComponent(c.section)}`;
  return el("blockquote", { class: "citation" },
    el("p", { text: `“${c.excerpt}”` }),
    el("a", { href, target: "_blank", rel: "noopener", class: "cite-link", text: `${c.document} § ${c.section_title || c.section}` }));
}

function ruleChain(kb, rules) {
  return el("ol", { class: "chain" }, rules.map((r) => el("li", { "data-rule": r.rule },
    el("p", {}, el("strong", { text: `${r.rule}: ` }), r.text),
    el("p", { class: "effect", text: `here: ${r.cause} ${r.cause_direction} → ${r.effect} ${r.effect_direction}` }),
    (r.citations || []).map((c) => citationBlock(kb, c)))));
}

function observationsBlock(obs) {
  const qualified = obs.qualified || {};
  const moved = Object.entries(qualified).filter(([, d]) => d !== "normal");
  const reading = (t) => {
    const v = obs.readings?.[t];
    return finite(v) ? ` ${valueOf(t, v)}${state.signals[t]?.unit ? ` ${state.signals[t].unit}` : ""}` : "";
  };
  return el("div", { class: "observed" },
    el("p", { text: `Read ${fixed(obs.at_min, 0)} min after the onset:` }),
    moved.length
      ? el("ul", { class: "readings" }, moved.map(([t, d]) => el("li", {}, el("span", { class: "mono", text: t }), `${reading(t)} `, el("strong", { text: d }))))
      : el("p", { text: "every reading inside its normal band." }));
}

function diagnosisBlock(kb, diag) {
  return el("div", {}, diag.slice(0, 3).map((d) => el("div", { class: "diagnosis" },
    el("p", {}, el("strong", { text: `#${d.rank} ` }), el("span", { class: "mono malfunction", text: (d.malfunctions || []).join(" + ") }), " ",
      (d.causes || []).map((c) => `${c.title} (${c.root} ${c.direction})`).join(" + ")),
    (d.causes || []).flatMap((c) => (c.explains || []).map((x) => el("details", {},
      el("summary", { text: `explains ${x.tag} ${x.direction}` }), ruleChain(kb, x.rules || [])))))));
}

function candidatesBlock(candidates) {
  if (!candidates?.length) return [];
  return [el("h3", { text: "Candidate plans trained" }),
    el("div", { class: "table-wrap" }, el("table", { class: "table", id: "candidates" },
      el("thead", {}, el("tr", {}, ["Plan", "Elements", "Score (reward)", "Settles at", "Peak deviation", ""].map((h) => el("th", { scope: "col", text: h })))),
      el("tbody", {}, candidates.map((c, i) => {
        const k = c.kpis || {};
        const score = finite(c.score) ? c.score : k.reward;
        return el("tr", { class: c.chosen ? "chosen" : "" },
          el("th", { scope: "row", text: `#${c.rank ?? i + 1}` }),
          el("td", { class: "mono", text: (c.elements || []).join(", ") }),
          el("td", { text: fixed(score, 2) }),
          el("td", { text: finite(k.settle_min) ? `t+${k.settle_min} min` : "not settled" }),
          el("td", { text: num(k.peak_deviation) }),
          el("td", { text: c.chosen ? "chosen" : "" }));
      }))))];
}

function whyNotAnswer(p, a, w) {
  const parts = [el("p", {}, el("strong", { text: w.feasible ? "Possible, but worse: " : "Not possible: " }), w.summary)];
  if (w.reasons?.length) parts.push(el("ul", {}, w.reasons.map((r) => el("li", { text: r }))));
  if (w.feasible) {
    const train = el("button", { type: "button", class: "secondary", text: `Train and simulate the plan with ${a.element}`,
      onclick: async () => {
        train.disabled = true;
        try {
          const r = await api("POST", `/procedures/${encodeURIComponent(p.id)}/why-not`, { element: a.element, train: true });
          if (r.training?.started) {
            await loadHistory();
            select(r.training.procedure_id);
          } else {
            train.after(el("p", { text: r.training?.reason || "not started" }));
          }
        } catch (err) {
          train.after(el("p", { class: "error", text: err.message }));
        } finally {
          train.disabled = false;
        }
      } });
    parts.push(train);
  }
  return parts;
}

function alternativeBlock(p, kb, a) {
  const answerId = `why-not-${a.element.replace(/[^A-Za-z0-9_-]/g, "_")}`;
  const answer = el("div", { class: "why-not-answer", id: answerId, "aria-live": "polite", hidden: true });
  const button = el("button", { type: "button", class: "secondary why-not", "data-element": a.element, "aria-controls": answerId,
    text: `Why not ${a.element}?`,
    onclick: async () => {
      button.disabled = true;
      fill(answer, el("p", { text: "Asking the planner…" }));
      answer.hidden = false;
      try {
        const w = await api("POST", `/procedures/${encodeURIComponent(p.id)}/why-not`, { element: a.element });
        fill(answer, ...whyNotAnswer(p, a, w));
      } catch (err) {
        fill(answer, el("p", { class: "error", text: err.message }));
      } finally {
        button.disabled = false;
      }
    } });
  const rules = (a.rejected_because || []).flatMap((r) => r.rules || []);
  return el("div", { class: "alternative", "data-element": a.element },
    el("p", {}, el("strong", { class: "mono", text: a.element }), " was not chosen:"),
    el("ul", {}, (a.rejected_because || []).map((r) => el("li", { text: r.text }))),
    rules.length ? el("details", {}, el("summary", { text: `the rules behind it (${rules.length})` }), ruleChain(kb, rules)) : null,
    button, answer);
}

function renderExplanation(p, e) {
  const kb = p.request?.knowledge_base || "vam-feed";
  fill($("#diagnosis"),
    el("h3", { text: "Diagnosis" }),
    e.observations ? observationsBlock(e.observations) : null,
    diagnosisBlock(kb, e.diagnosis || []),
    (e.discriminators || []).map((x) => el("p", { text: x.text || x.summary || JSON.stringify(x) })),
  );
  const moves = e.manipulations || [];
  fill($("#choices"),
    el("h3", { text: "What to move and why" }),
    moves.length
      ? moves.map((m) => el("div", { class: "choice", "data-element": m.element },
        el("p", { class: "choice-head" }, el("strong", { text: `Step ${m.step}: ` }),
          m.action === "switch_mode" ? `switch ${m.controller} to ${m.mode}` : `move ${m.element} ${m.direction}`),
        ruleChain(kb, m.because || [])))
      : el("p", { text: "No manipulation is needed." }),
  );
  fill($("#candidates-box"), ...candidatesBlock(p.candidates || e.candidates));
  const alts = e.alternatives || [];
  fill($("#alternatives"),
    el("h3", { text: "Rejected alternatives" }),
    alts.length ? alts.map((a) => alternativeBlock(p, kb, a)) : el("p", { text: "No other element could act on the goal." }),
  );
}

// ----- start ------------------------------------------------------------------------------
async function cancelCurrent() {
  const id = state.current;
  if (!id) return;
  $("#cancel").disabled = true;
  try {
    await api("DELETE", `/procedures/${encodeURIComponent(id)}`);
    progressText("Cancelling…");
  } catch (err) {
    if (err.status === 401) showServerErrors(err);
    progressText(`Cannot cancel: ${err.message}`);
  } finally {
    $("#cancel").disabled = false;
  }
}

function openFromHash() {
  const id = decodeURIComponent(location.hash.slice(1));
  if (id && id !== "content") openProcedure(id);
}

async function start() {
  setupCharts();
  $("#request-form").addEventListener("submit", submitRequest);
  $("#scenario").addEventListener("change", () => { clearErrors(); renderParams(); });
  $("#cancel").addEventListener("click", cancelCurrent);
  window.addEventListener("hashchange", openFromHash);
  // the skip link moves focus without touching the address (which names the procedure)
  $(".skip").addEventListener("click", (ev) => { ev.preventDefault(); $("#content").focus(); });
  if (token()) {
    $("#token-box").hidden = false;
    $("#token").value = token();
  }
  const [scenarios, kbs, signals] = await Promise.all([
    api("GET", "/scenarios"), api("GET", "/knowledge-bases"), api("GET", "/signals")]);
  state.scenarios = scenarios;
  for (const s of signals) state.signals[s.tag] = s;
  fill($("#scenario"), ...scenarios.map((s) => el("option", { value: s.name, text: s.title || s.name })));
  fill($("#knowledge-base"), ...kbs.map((k) => el("option", { value: k.id, text: `${k.id} (${k.title})` })));
  renderParams();
  await loadHistory();
  openFromHash();
  document.body.dataset.ready = "true";
}

window.addEventListener("DOMContentLoaded", () => {
  start().catch((err) => {
    notice(`Cannot reach the service: ${err.message}. Reload the page when it is back.`);
    $("#error-form").textContent = `Cannot reach the service: ${err.message}`;
  });
});
