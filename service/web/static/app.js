// opsynth operator client: a plain ES module over the REST API; Chart.js is served by opsynth.

const $ = (sel) => document.querySelector(sel);
const FINISHED = new Set(["done", "failed", "cancelled"]);
const STAGES = ["queued", "planning", "training", "extracting", "done"];
const RUNS = ["proposed", "pid", "oracle"];
// High-performance HMI (ISA-101): normal data in neutral greys, told apart by weight and dash;
// colour only for what is abnormal (a signal past an alarm or trip limit, a negative margin).
const RUN_STYLE = {
  proposed: { label: "Procedure", color: "#111418", width: 3.5, dash: [] },
  pid: { label: "PID alone", color: "#4a5561", width: 2.5, dash: [9, 5] },
  oracle: { label: "Oracle (best possible)", color: "#6f7a85", width: 2.5, dash: [3, 3] },
};
// one shade per candidate plan on the training curve
const CANDIDATE_COLORS = ["#111418", "#4a5561", "#6f7a85", "#2f3843"];
const LIMIT_STYLE = {
  normal: { label: "Normal", color: "#2f3843", dash: [2, 3], width: 1.5 },
  alarm: { label: "Alarm band", color: "#b35c00", dash: [12, 5], width: 2, band: "rgba(214, 140, 0, 0.16)" },
  trip: { label: "Trip band", color: "#c1121f", dash: [4, 3], width: 2.5, band: "rgba(193, 18, 31, 0.14)" },
};
const MARKER_STYLE = { label: "Steps", color: "#111418" };
const ABNORMAL = { alarm: "#b35c00", trip: "#c1121f" };
const TOKEN_KEY = "opsynth-token";
const EXEC_KEY = (id) => `opsynth-exec-${id}`;
// Seconds between history refreshes: while something runs, when all is finished, after an outage.
const HISTORY_POLL_S = { running: 3, idle: 10, outage: 2 };
const MAX_MULTIPLES = 6;

const state = {
  scenarios: [],
  signals: {}, // tag -> signal row of the plant on screen (GET /signals)
  signalTables: {}, // plant id ("" for the service's default) -> {tag: row}
  current: null, // id of the procedure on screen
  openSeq: 0, // guards against an older openProcedure finishing after a newer one
  source: null,
  lastSeq: 0,
  live: null, // {id, budget, stopAt, segment, lastTimesteps} while a run is followed
  curve: null,
  trend: null,
  multiples: [],
  historyTimer: null,
  outage: false, // the history could not be loaded: the notice says so until it can again
  scrollOnShow: false, // bring the result into view once it is drawn (a selection or deep link)
  shownProcedure: null, // the finished procedure on screen (GET /procedures/{id})
  explanation: null,
  variant: 0,
  exec: null, // {id, variant, start (ms since epoch), checked: Set of step indices}
  ticker: null,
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
const pad2 = (n) => String(n).padStart(2, "0");
// Local wall-clock time of a moment (ms since the epoch) as HH:MM:SS.
const clock = (ms) => {
  const d = new Date(ms);
  return `${pad2(d.getHours())}:${pad2(d.getMinutes())}:${pad2(d.getSeconds())}`;
};
// A duration in ms as m:ss (h:mm:ss past an hour).
const duration = (ms) => {
  const s = Math.max(0, Math.round(ms / 1000));
  const h = Math.floor(s / 3600);
  const m = Math.floor((s % 3600) / 60);
  return h ? `${h}:${pad2(m)}:${pad2(s % 60)}` : `${m}:${pad2(s % 60)}`;
};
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

function notice(text, kind = "") {
  const n = $("#notice");
  n.textContent = text || "";
  n.hidden = !text;
  n.dataset.kind = text ? kind : "";
}

const hasChart = () => typeof window.Chart === "function";

function setupCharts() {
  if (!hasChart()) {
    notice("The chart library is not installed on this server (run `npm ci --prefix service/web`, "
      + "which `make serve` does); tables and explanations still work.", "setup");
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
  fill($("#param-descriptions"), ...(sc ? sc.params : []).map((p) => el("li", { id: `hint-param-${p.name}` },
    el("strong", { class: "mono", text: p.name }), `: ${p.description}`)));
  const box = $("#param-fields");
  fill(box, ...(sc ? sc.params : []).map((p) => {
    const id = `param-${p.name}`;
    return el("div", { class: "param" },
      el("label", { for: id, text: `${p.name} (${num(p.min)}–${num(p.max)} ${p.unit})` }),
      el("input", { id, name: p.name, type: "number", step: "any", inputmode: "decimal", value: p.default,
        min: p.min, max: p.max, "data-param": p.name, "aria-describedby": `hint-${id} error-${id}` }),
      el("p", { class: "field-error", id: `error-${id}` }));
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

const TRAINING_FIELDS = { timesteps: "timesteps", wall_time_s: "wall-time", seed: "seed", candidates: "candidates", reuse: "reuse", ranges: "family" };

// The one line above the submit button that says when training stops.
function renderBudget() {
  const steps = Number($("#timesteps").value);
  const wall = Number($("#wall-time").value);
  $("#budget-summary").textContent = `Training stops at ${finite(steps) && $("#timesteps").value !== "" ? int.format(steps) : "?"} steps `
    + `or ${finite(wall) && $("#wall-time").value !== "" ? num(wall) : "?"} s, whichever first.`;
}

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
  // The server names the first parameter outside its range (and none while another field has
  // the wrong type): every other parameter is checked here against the range GET /scenarios gave.
  for (const msg of rangeProblems()) {
    if (msg.input.getAttribute("aria-invalid") === "true") continue;
    showFieldError(msg.input, msg.text);
    first = first || msg.input;
  }
  if (first && first.focus && first.tagName !== "FIELDSET") first.focus();
}

// Each scenario parameter that is empty or outside its range, with the range in plant words.
function rangeProblems() {
  const sc = currentScenario();
  const out = [];
  for (const prm of sc?.params || []) {
    const input = paramInput(prm.name);
    if (!input) continue;
    const raw = input.value;
    const v = Number(raw);
    if (raw === "" || !Number.isFinite(v)) {
      out.push({ input, text: `parameter '${prm.name}' is missing: give a number in ${num(prm.min)}..${num(prm.max)} ${prm.unit}` });
    } else if (v < prm.min || v > prm.max) {
      out.push({ input, text: `parameter '${prm.name}' = ${num(v)} is outside its range ${num(prm.min)}..${num(prm.max)} ${prm.unit}` });
    }
  }
  return out;
}

function numberOrNull(value) {
  return value === "" ? null : Number(value);
}

function requestBody() {
  const params = {};
  for (const input of document.querySelectorAll("[data-param]")) params[input.dataset.param] = numberOrNull(input.value);
  const training = {
    timesteps: numberOrNull($("#timesteps").value),
    wall_time_s: numberOrNull($("#wall-time").value),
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

// The last 50 procedures. The list keeps refreshing (every few seconds while one runs, less
// often when all are finished) so runs started elsewhere (the CLI, another operator) show up;
// an outage is said in the notice, which clears once the service answers again.
async function loadHistory() {
  clearTimeout(state.historyTimer);
  let items;
  try {
    items = await api("GET", "/procedures?limit=50");
  } catch (err) {
    state.outage = true;
    notice(`History unavailable: ${err.message}. Retrying every ${HISTORY_POLL_S.outage} s.`, "outage");
    state.historyTimer = setTimeout(loadHistory, HISTORY_POLL_S.outage * 1000);
    return;
  }
  if (state.outage) {
    state.outage = false;
    if ($("#notice").dataset.kind === "outage") notice("");
  }
  $("#history-empty").hidden = items.length > 0;
  fill($("#history"), ...items.map((p) => el("li", {},
    el("button", { type: "button", class: "history-item", "data-id": p.id,
      "aria-current": p.id === state.current ? "true" : null, onclick: () => select(p.id) },
    el("span", { class: "history-line" },
      el("span", { class: `badge ${p.status}`, text: p.status }),
      el("span", { class: "history-scenario", text: describeScenario(p.scenario) })),
    el("span", { class: "history-when", text: `${new Date(p.created_at).toLocaleString()} · ${short(p.id)}` }),
    p.error && p.status !== "cancelled" ? el("span", { class: "history-error", text: p.error }) : null))));
  const running = items.some((p) => !FINISHED.has(p.status));
  state.historyTimer = setTimeout(loadHistory, (running ? HISTORY_POLL_S.running : HISTORY_POLL_S.idle) * 1000);
}

function markCurrentInHistory() {
  document.querySelectorAll("#history button").forEach((b) => {
    if (b.dataset.id === state.current) b.setAttribute("aria-current", "true");
    else b.removeAttribute("aria-current");
  });
}

// Open a procedure through the address (so reload and back keep it); the result is scrolled
// into view once it is drawn.
function select(id) {
  state.scrollOnShow = true;
  if (location.hash === `#${id}`) openProcedure(id);
  else location.hash = id;
}

// After a selection or a deep link: bring what was drawn into view (in one column the
// procedure is below the form and the history).
function scrollToShown(target) {
  if (!state.scrollOnShow) return;
  state.scrollOnShow = false;
  const node = target || $("#content");
  const top = node.getBoundingClientRect().top;
  if (top < 0 || top > window.innerHeight * 0.25) node.scrollIntoView({ block: "start" });
}

// ----- progress ---------------------------------------------------------------------------
function setStage(stage, outcome) {
  const at = STAGES.indexOf(stage);
  document.querySelectorAll("#stages li").forEach((li) => {
    const i = STAGES.indexOf(li.dataset.stage);
    li.className = i === at ? (outcome === "failed" ? "failed" : outcome === "cancelled" ? "cancelled" : "current") : i < at ? "past" : "";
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

// A service restart put the run back in the queue: it is trained again from the start, the
// same seeded run, so what was drawn of it is dropped (it is not a second candidate plan).
function restartTraining(reason) {
  const live = state.live;
  live.restarts += 1;
  live.segments = [];
  live.lastTimesteps = null;
  if (state.curve) {
    state.curve.data.datasets = [];
    state.curve.update();
  }
  const note = $("#restart-note");
  note.textContent = `Training restarted after a service restart${reason ? ` (${reason})` : ""}; the curve shows the run since then.`;
  note.hidden = false;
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
  if (status === "failed") {
    setStage($("#stages").dataset.stage || "planning", "failed");
    return;
  }
  if (status === "cancelled") {
    setStage($("#stages").dataset.stage || "planning", "cancelled");
    progressText("Cancelled.");
    return;
  }
  setStage(status);
  if (status === "queued") progressText("Waiting for a free worker");
  if (status === "planning") progressText("Planning: reading the plant, diagnosing the cause, choosing the elements to move");
  if (status === "training") progressText("Training: computing the oracle (the best possible response) first");
  if (status === "done") {
    $("#train-progress").hidden = true;
    progressText("Procedure ready");
  }
}

// The budget and the time limit training runs against, in words.
function limitsText(live) {
  const parts = [];
  if (live.budget) parts.push(`${int.format(live.budget)} steps`);
  if (finite(live.wallTime)) parts.push(`${num(live.wallTime)} s`);
  return parts.join(" or ");
}

function onProgress(data) {
  const live = state.live;
  if (!live) return;
  // a replayed (finished) procedure keeps "Procedure ready"; the stage is live news only
  if (data.stage && live.following) setStage(data.stage);
  if (data.oracle_reward !== undefined) {
    const seg = newSegment(data.elements);
    seg.oracle = Number(data.oracle_reward);
    drawOracleLine(seg);
    if (live.following) {
      setStage("training");
      progressText(`Oracle reward ${fixed(seg.oracle, 2)}; training PPO${data.elements ? ` on ${data.elements.join(", ")}` : ""} (stops at ${limitsText(live)})`);
    }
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
    if (finite(data.elapsed_s)) live.elapsed = Number(data.elapsed_s);
    $("#curve-box").hidden = false;
    drawOracleLine(seg);
    const bar = $("#train-progress");
    if (live.budget) {
      bar.hidden = !live.following;
      bar.value = Math.min(1, x / live.budget);
    }
    const reachedStop = seg.oracle !== null && finite(data.eval_reward) && Number(data.eval_reward) >= live.stopAt * seg.oracle;
    if (!live.following) {
      // replay: nothing to say until the stream ends
    } else if (repeated || (live.budget && x >= live.budget) || reachedStop) {
      setStage("extracting");
      progressText(`Trained ${int.format(x)} steps; extracting the procedure and simulating it against PID and the oracle`);
    } else {
      const time = finite(data.elapsed_s) ? ` · ${fixed(data.elapsed_s, 1)} s${finite(live.wallTime) ? ` of at most ${num(live.wallTime)} s` : ""}` : "";
      progressText(`Training: ${int.format(x)} of ${int.format(live.budget)} steps${time} · mean episode reward `
        + `${fixed(data.episode_reward_mean, 2)}${seg.oracle !== null ? ` (oracle ${fixed(seg.oracle, 2)})` : ""}`);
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
  state.live = { id, following, budget: t.timesteps || 0, wallTime: t.wall_time_s, stopAt: t.stop_at ?? 0.99, segments: [],
    lastTimesteps: null, elapsed: null, many: (t.candidates || 1) > 1, restarts: 0, started: false };
  state.lastSeq = 0;
  $("#restart-note").hidden = true;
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
    const status = e.data.status;
    // back in the queue after planning or training had begun: the service restarted
    if (status === "queued" && state.live.started) restartTraining(e.data.reason);
    if (status === "planning" || status === "training") state.live.started = true;
    if (STAGES.includes(status) && status !== "done") state.live.lastStage = status;
    if (following) onStatus(status);
    // a stored policy's procedure is drawn at once: its oracle comparison follows
    if (following && status === "done") {
      state.live.opened = true;
      openProcedure(id, { replayed: true });
    }
  });
  source.addEventListener("progress", (ev) => {
    const e = fresh(ev);
    if (e) onProgress(e.data);
  });
  source.addEventListener("comparisons", (ev) => {
    // redrawn with the oracle, unless what is drawn has it already (a replay)
    if (fresh(ev) && (following || p.comparisons === "pending")) openProcedure(id, { replayed: true });
  });
  source.addEventListener("end", () => {
    source.close();
    if (state.source === source) state.source = null;
    if (state.current !== id) return;
    if (!following) summarizeTraining(p);
    if (following) {
      loadHistory();
      if (!state.live.opened) openProcedure(id, { replayed: true });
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

// TrainingResult.stopped (agent/runs.py) in words
const STOPPED_BY = {
  timesteps: "the step budget",
  wall_time: "the time limit",
  reward_threshold: "coming near the oracle",
};

// After a replay: what the training did, in one line; a failed run marks where it stopped.
function summarizeTraining(p) {
  const live = state.live;
  const segs = live.segments.filter((s) => s.mean.length || s.eval.length);
  $("#curve-box").hidden = segs.length === 0;
  if (p.status === "cancelled") {
    setStage(live.lastStage || "planning", "cancelled");
    progressText(`Cancelled while ${words(live.lastStage || "queued")}.`);
    return;
  }
  if (p.status !== "done") {
    setStage(live.lastStage || "planning", "failed");
    progressText(`Stopped while ${words(live.lastStage || "planning")}.`);
    return;
  }
  setStage("done");
  const restarted = live.restarts ? " Training restarted after a service restart." : "";
  if (!segs.length) {
    progressText(`Procedure ready. ${p.reused ? "No training: a stored policy answered." : "No training was needed or recorded."}${restarted}`);
    return;
  }
  if (segs.length > 1) {
    progressText(`Procedure ready. Trained ${segs.length} candidate plans one after the other; their scores are under “Candidate plans trained”.${restarted}`);
    return;
  }
  const last = segs[0];
  const mean = last.mean[last.mean.length - 1];
  const tr = p.training || {};
  const steps = finite(tr.timesteps) ? tr.timesteps : live.lastTimesteps || 0;
  const elapsed = finite(tr.elapsed_s) ? tr.elapsed_s : live.elapsed;
  const by = tr.stopped ? `; stopped by ${STOPPED_BY[tr.stopped] || words(tr.stopped)}` : "";
  const limits = limitsText(live);
  progressText(`Procedure ready. Trained ${int.format(steps)} steps${finite(elapsed) ? ` in ${fixed(elapsed, 1)} s` : ""}`
    + `${limits ? ` (limits: ${limits}${by})` : by}`
    + `${mean ? `; final mean episode reward ${fixed(mean.y, 2)}` : ""}${last.oracle !== null ? ` (oracle ${fixed(last.oracle, 2)})` : ""}.${restarted}`);
}

// ----- result -----------------------------------------------------------------------------
function show(...sections) {
  for (const s of ["#empty", "#progress-panel", "#failure-panel", "#result"]) $(s).hidden = !sections.includes(s);
}

async function openProcedure(id, { replayed = false } = {}) {
  const seq = ++state.openSeq;
  state.current = id;
  markCurrentInHistory();
  if ($("#notice").dataset.kind !== "outage" && $("#notice").dataset.kind !== "setup") notice("");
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
    $("#failure-panel").className = "panel failure";
    $("#failure-title").textContent = "Cannot open this procedure";
    $("#failure-text").textContent = err.message;
    fill($("#failure-details"));
    shown();
    scrollToShown();
    return;
  }
  if (seq !== state.openSeq) return;
  $("#procedure-id").textContent = short(id);
  const panel = $("#progress-panel");
  if (!FINISHED.has(p.status)) {
    stopTicker();
    show("#progress-panel");
    panel.classList.remove("after");
    $("#progress-title").textContent = "Working on it";
    $("#cancel").hidden = false;
    $("#train-progress").hidden = true;
    $("#curve-box").hidden = false;
    setStage(p.status);
    onStatus(p.status);
    follow(p, true);
    scrollToShown(panel);
    state.scrollOnShow = true; // and again to the result once it is drawn
    return;
  }
  $("#cancel").hidden = true;
  $("#train-progress").hidden = true;
  panel.classList.add("after");
  $("#progress-title").textContent = p.status === "done" ? "How it was trained" : "Where it stopped";
  if (replayed) {
    summarizeTraining(p);
  } else {
    setStage(p.status === "done" ? "done" : "planning", p.status === "done" ? undefined : p.status);
    progressText("");
    $("#curve-box").hidden = true; // shown by the first training point the replay brings
    follow(p, false);
  }
  if (p.status !== "done") {
    stopTicker();
    show("#failure-panel", "#progress-panel");
    await renderFailure(p, seq);
    shown();
    scrollToShown();
    return;
  }
  show("#result", "#progress-panel");
  state.explanation = null;
  await useSignalsOf(p);
  if (seq !== state.openSeq) return;
  renderResult(p);
  scrollToShown();
  try {
    const explanation = await api("GET", `/procedures/${encodeURIComponent(id)}/explanation`);
    if (seq === state.openSeq) {
      state.explanation = explanation;
      renderExplanation(p, explanation);
      renderSteps(p); // with the per-step evidence the explanation carries
      renderActionCard(p); // with the forecast that decided whether to act
    }
  } catch (err) {
    if (seq === state.openSeq) fill($("#diagnosis"), el("p", { class: "error", text: `Explanation unavailable: ${err.message}` }));
  }
  shown();
}

async function renderFailure(p, seq) {
  const cancelled = p.status === "cancelled";
  // a cancel is an operator's decision, not a fault: neutral, not red
  $("#failure-panel").className = cancelled ? "panel cancelled" : "panel failure";
  $("#failure-title").textContent = cancelled ? "Cancelled" : "No procedure";
  $("#failure-text").textContent = cancelled
    ? `Cancelled on request${p.error && !/^cancel/i.test(p.error) ? `: ${p.error}` : ""}. Nothing was run on the plant; start it again from the form if it is still needed.`
    : p.error || `${p.status}, no reason recorded`;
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

// The signal table (units, ranges, limits) of the procedure's plant: the service's default
// plant's is loaded at start; a procedure that names another plant has its own fetched once.
async function useSignalsOf(p) {
  const plant = p.request?.plant || p.procedure?.plant || "";
  if (!state.signalTables[plant]) {
    try {
      const rows = await api("GET", `/signals?plant=${encodeURIComponent(plant)}`);
      state.signalTables[plant] = Object.fromEntries(rows.map((s) => [s.tag, s]));
    } catch {
      state.signalTables[plant] = state.signalTables[""];
    }
  }
  state.signals = state.signalTables[plant];
}

// ----- variants ---------------------------------------------------------------------------
// The procedure's variants (fewer operator actions against the objective) when the API returns
// them (`procedure.variants`), else the one procedure. Each: name, label, steps, the proposed
// run's KPI block and trajectory (falling back to the procedure's own).
function variantsOf(p) {
  const proc = p.procedure || {};
  const list = Array.isArray(proc.variants) ? proc.variants.filter((v) => v && Array.isArray(v.steps)) : [];
  if (!list.length) return [{ name: null, label: "the procedure", steps: proc.steps || [], kpis: null, trajectory: null }];
  return list.map((v, i) => ({
    name: v.name ?? v.id ?? `variant-${i + 1}`,
    label: v.label || v.title || v.name || `Variant ${i + 1}`,
    steps: v.steps,
    kpis: v.kpis?.proposed ?? (finite(v.kpis?.reward) ? v.kpis : null),
    trajectory: v.trajectory ?? v.trajectories?.proposed ?? null,
    actions: v.actions ?? v.n_actions ?? v.steps.length,
    isDefault: v.default === true || (proc.default_variant !== undefined && proc.default_variant === (v.name ?? v.id)),
  }));
}

function defaultVariant(list) {
  const i = list.findIndex((v) => v.isDefault);
  return i >= 0 ? i : 0;
}

// The procedure as the chosen variant has it: its steps, KPIs and proposed trajectory.
function viewOf(p) {
  const list = variantsOf(p);
  const v = list[Math.min(state.variant, list.length - 1)] || list[0];
  const traj = p.procedure?.trajectories || {};
  return {
    variant: v,
    many: list.length > 1,
    steps: v.steps,
    kpis: { ...(p.kpis || {}), ...(v.kpis ? { proposed: v.kpis } : {}) },
    trajectories: { ...traj, ...(v.trajectory ? { proposed: v.trajectory } : {}) },
    target: p.procedure?.objective?.target || "PC130.PV",
  };
}

function renderVariants(p) {
  const list = variantsOf(p);
  const box = $("#variant-box");
  box.hidden = list.length < 2;
  const pick = $("#variant");
  pick.replaceChildren(...list.map((v, i) => el("option", { value: String(i),
    text: `${v.label}: ${v.actions} action${v.actions === 1 ? "" : "s"}${v.kpis && finite(v.kpis.reward) ? `, reward ${fixed(v.kpis.reward, 2)}` : ""}` })));
  pick.value = String(state.variant);
  pick.disabled = Boolean(state.exec);
  pick.onchange = () => {
    state.variant = Number(pick.value);
    renderResult(p, { keepVariant: true });
  };
}

// ----- steps, execution and the action card -----------------------------------------------
const isNumber = (v) => typeof v === "number" && Number.isFinite(v);
const controllerOf = (s) => s.controller || String(s.element || "").split(".")[0];

function stepValueText(s) {
  if ((s.action || "move") === "mode") return String(s.mode ?? s.value ?? "");
  return isNumber(s.value) ? `${valueOf(s.element, s.value)} ${s.unit || ""}`.trim() : String(s.value ?? "");
}

function stepChangeText(s) {
  const action = s.action || "move";
  if (action === "mode") return "mode switch";
  const change = isNumber(s.change) ? `${changeOf(s.element, s.change)} ${s.unit || ""}`.trim() : "";
  return action === "end" ? `end state${change ? ` (${change})` : ""}` : change;
}

// One step as an instruction: "set PC130.SV to 0.685 MPaG", "switch PC130 to MAN", "set
// PC130.SV back to 0.784 MPaG (end state: PC130.PV ... settled)"; the step's reason, if any.
function stepInstruction(s) {
  const action = s.action || "move";
  const why = s.note ? ` (${s.note})` : "";
  if (action === "mode") return `switch ${controllerOf(s)} to ${s.mode ?? s.value}${why}`;
  if (action === "end") {
    if (!isNumber(s.value)) return s.text || s.note || `leave ${s.element} as it is (end state)`;
    return `set ${s.element} back to ${stepValueText(s)} (end state${s.note ? `: ${s.note}` : ""})`;
  }
  return `set ${s.element} to ${stepValueText(s)}${isNumber(s.change) ? ` (${changeOf(s.element, s.change)})` : ""}`;
}

// The simulated target at a step and five minutes later, under the procedure and PID alone:
// the explanation's evidence for the procedure's own steps, else read off the trajectories.
function evidenceFor(view, s) {
  const given = state.explanation?.evidence;
  if (!view.many && given?.target === view.target) {
    const e = (given.steps || []).find((x) => x.t_min === s.t_min && x.element === s.element);
    if (e) return e;
  }
  const at = (run, t) => {
    const tr = view.trajectories[run];
    const series = tr?.signals?.[view.target];
    if (!series) return null;
    const i = tr.t_min.indexOf(t);
    return i >= 0 ? series[i] : series[series.length - 1];
  };
  return { proposed_at_step: at("proposed", s.t_min), proposed_5_min_later: at("proposed", s.t_min + 5),
    pid_at_step: at("pid", s.t_min), pid_5_min_later: at("pid", s.t_min + 5) };
}

function evidenceText(view, s) {
  const e = evidenceFor(view, s);
  if (!finite(e.proposed_5_min_later)) return "—";
  const unit = state.signals[view.target]?.unit || "";
  return `${valueOf(view.target, e.proposed_5_min_later)} ${unit} (PID alone ${valueOf(view.target, e.pid_5_min_later)})`.replace(/\s+\(/, " (");
}

function loadExec(id) {
  try {
    const raw = localStorage.getItem(EXEC_KEY(id));
    if (!raw) return null;
    const e = JSON.parse(raw);
    return finite(e.start) ? { id, variant: Number(e.variant) || 0, variantName: e.variantName ?? null, start: Number(e.start), checked: new Set(e.checked || []) } : null;
  } catch {
    return null;
  }
}

function saveExec() {
  const e = state.exec;
  if (!e) return;
  localStorage.setItem(EXEC_KEY(e.id), JSON.stringify({ variant: e.variant, variantName: e.variantName, start: e.start, checked: [...e.checked] }));
}

const dueAt = (s) => state.exec.start + Number(s.t_min) * 60000;
const nextIndex = (steps) => (state.exec ? steps.findIndex((_, i) => !state.exec.checked.has(i)) : -1);

function renderSteps(p) {
  const view = viewOf(p);
  const steps = view.steps;
  const executing = Boolean(state.exec);
  const unit = state.signals[view.target]?.unit;
  $("#procedure-note").textContent = p.procedure?.note
    || `${steps.length} step${steps.length === 1 ? "" : "s"}${view.many ? ` (${view.variant.label})` : ""} from t+0, the start.`;
  const table = $("#steps");
  table.classList.toggle("executing", executing);
  const heads = [["done", "Done"], ["clock", "Clock"], ["minute", "Minute"], ["element", "Element"], ["value", "Set to"],
    ["change", "Change"], ["evidence", `${view.target} 5 min later${unit ? "" : ""}`]];
  fill(table.querySelector("thead tr"), ...heads.map(([k, h]) => el("th", { scope: "col", "data-col": k, class: k === "done" || k === "clock" ? "exec-col" : null, text: h })));
  const next = nextIndex(steps);
  fill(table.querySelector("tbody"), ...steps.map((s, i) => {
    const checked = executing && state.exec.checked.has(i);
    const box = executing
      ? el("input", { type: "checkbox", class: "check-off", "data-step": String(i), checked, "aria-label": `Step ${i + 1} done: ${stepInstruction(s)}`,
        onchange: (ev) => checkOff(p, i, ev.target.checked) })
      : el("span", { class: "print-box", "aria-hidden": "true", text: "☐" });
    return el("tr", { class: [i === next ? "next" : "", checked ? "checked" : ""].join(" ").trim() || null, "aria-current": i === next ? "step" : null,
      "data-step": String(i), "data-action": s.action || "move" },
    el("td", { class: "exec-col", "data-col": "done", "data-label": "Done" }, box),
    el("td", { class: "exec-col", "data-col": "clock", "data-label": "Clock", text: executing ? clock(dueAt(s)) : "" }),
    el("td", { "data-col": "minute", "data-label": "Minute", text: `t+${s.t_min} min` }),
    el("td", { class: "mono", "data-col": "element", "data-label": "Element", text: (s.action || "move") === "mode" ? controllerOf(s) : s.element }),
    el("td", { "data-col": "value", "data-label": "Set to", text: stepValueText(s) }),
    el("td", { "data-col": "change", "data-label": "Change", text: stepChangeText(s) }),
    el("td", { "data-col": "evidence", "data-label": `${view.target} 5 min later`, text: evidenceText(view, s) }));
  }));
  renderExecStatus(p);
}

function checkOff(p, i, done) {
  if (!state.exec) return;
  if (done) state.exec.checked.add(i);
  else state.exec.checked.delete(i);
  saveExec();
  renderSteps(p);
  renderActionCard(p);
}

function startExecution(p) {
  if (state.exec) {
    localStorage.removeItem(EXEC_KEY(p.id));
    state.exec = null;
  } else {
    state.exec = { id: p.id, variant: state.variant, variantName: variantsOf(p)[state.variant]?.name ?? null, start: Date.now(), checked: new Set() };
    saveExec();
  }
  renderExecution(p);
}

function renderExecution(p) {
  const executing = Boolean(state.exec);
  $("#execute").textContent = executing ? "Stop execution" : "Start";
  $("#execute").className = executing ? "secondary" : "";
  $("#variant").disabled = executing;
  renderSteps(p);
  renderActionCard(p);
  renderPrintHeader(p);
}

// The countdown to the next step and what has been done, updated by the ticker every second.
function renderExecStatus(p) {
  const status = $("#exec-status");
  const countdown = $("#exec-countdown");
  if (!state.exec) {
    status.hidden = true;
    countdown.hidden = true;
    return;
  }
  const steps = viewOf(p).steps;
  const done = state.exec.checked.size;
  status.hidden = false;
  status.textContent = `Started at ${clock(state.exec.start)}; ${done} of ${steps.length} step${steps.length === 1 ? "" : "s"} checked off.`;
  const i = nextIndex(steps);
  countdown.hidden = false;
  if (i < 0) {
    countdown.textContent = "Every step is checked off.";
    countdown.className = "countdown";
    return;
  }
  const left = dueAt(steps[i]) - Date.now();
  const when = left > 0 ? ` at ${clock(dueAt(steps[i]))}, in ${duration(left)}`
    : left > -60000 ? `, due now (${clock(dueAt(steps[i]))})`
      : `, due since ${clock(dueAt(steps[i]))} (${duration(-left)} ago)`;
  countdown.textContent = `Next: step ${i + 1}${when}: ${stepInstruction(steps[i])}`;
  countdown.className = left > 0 ? "countdown" : "countdown due";
}

function tick() {
  const p = state.shownProcedure;
  if (!p || state.current !== p.id) return;
  renderExecStatus(p);
  renderActionCard(p);
}

function stopTicker() {
  clearInterval(state.ticker);
  state.ticker = null;
}

function diagnosisLine(p) {
  const d = (p.plan?.diagnosis || [])[0];
  if (!d) return "no malfunction diagnosed";
  const causes = (d.causes || []).map((c) => `${c.title}: ${c.root} ${c.direction}`).join(" + ");
  const others = (p.plan?.diagnosis || []).length - 1;
  return `${causes || (d.malfunctions || []).join(" + ")}${others > 0 ? `; ${others} other explanation${others === 1 ? "" : "s"} ranked lower` : ""}`;
}

// The first violation of a run, in plant words: "PID alone crosses PC130.PV alarm hi 0.834 at t+11 min".
function crossingText(v) {
  const unit = state.signals[v.tag]?.unit ? ` ${state.signals[v.tag].unit}` : "";
  return `${RUN_STYLE[v.run]?.label || v.run} crosses ${v.tag} ${words(v.kind)} ${num(v.limit)}${unit} at t+${num(v.t_min)} min`;
}

function renderActionCard(p) {
  const view = viewOf(p);
  const steps = view.steps;
  const unit = state.signals[view.target]?.unit || "";
  // the forecast of PID alone that decided whether to act (a target still inside its band)
  const ahead = state.explanation?.observations?.forecast;
  fill($("#action-diagnosis"), el("strong", { text: "Diagnosis: " }), diagnosisLine(p),
    ahead?.act ? [". ", el("span", { class: "ac-forecast", text: ahead.text })] : null);
  const stepBox = $("#action-step");
  if (!steps.length) {
    fill(stepBox, el("strong", { text: "Nothing to do: " }), p.procedure?.note || "the plant's own control handles it.",
      ahead ? [". ", el("span", { class: "ac-forecast", text: ahead.text })] : null);
  } else {
    const i = state.exec ? nextIndex(steps) : 0;
    if (i < 0) {
      fill(stepBox, el("strong", { text: "All steps done. " }), `Checked off ${steps.length} of ${steps.length}.`);
    } else {
      const s = steps[i];
      let when;
      if (state.exec) {
        const left = dueAt(s) - Date.now();
        when = `at ${clock(dueAt(s))} (t+${s.t_min} min, ${left > 0 ? `in ${duration(left)}` : "due now"})`;
      } else {
        when = `at ${clock(Date.now() + s.t_min * 60000)} if started now (t+${s.t_min} min)`;
      }
      fill(stepBox, el("strong", { text: state.exec ? `Next, step ${i + 1} of ${steps.length}, ` : "First step, " }), `${when}: `,
        el("span", { class: "ac-instruction", text: stepInstruction(s) }), ".");
    }
  }
  const parts = [];
  if (steps.length) {
    const first = steps[0];
    const e = evidenceFor(view, first);
    if (finite(e.proposed_5_min_later)) {
      parts.push(`${view.target} at t+${first.t_min + 5} min ${valueOf(view.target, e.proposed_5_min_later)} ${unit} `
        + `(PID alone ${valueOf(view.target, e.pid_5_min_later)}, normal ${valueOf(view.target, state.signals[view.target]?.normal)})`);
    }
  }
  const violations = p.procedure?.limit_check?.violations || [];
  const pidCross = violations.find((v) => v.run === "pid");
  const ownCross = view.many ? null : violations.find((v) => v.run === "proposed");
  const k = view.kpis;
  const reward = k.proposed && finite(k.proposed.reward)
    ? `reward ${fixed(k.proposed.reward, 2)} (${k.pid ? `PID alone ${fixed(k.pid.reward, 2)}` : ""}${k.pid && k.oracle ? ", " : ""}${k.oracle ? `oracle ${fixed(k.oracle.reward, 2)}` : ""})`
    : null;
  fill($("#action-effect"), el("strong", { text: "Expected: " }), parts.join("; "), parts.length ? ". " : "",
    pidCross ? [el("span", { class: "abnormal alarm", text: crossingText(pidCross) }), "; "] : null,
    ownCross ? el("span", { class: "abnormal alarm", text: crossingText(ownCross) })
      : steps.length ? "the procedure stays inside the alarm limits" : null,
    reward ? `; ${reward}.` : ".");
}

function renderPrintHeader(p) {
  const view = viewOf(p);
  const sc = p.procedure?.scenario || p.request?.scenario || {};
  const title = state.scenarios.find((s) => s.name === sc.name)?.title || sc.name;
  const params = Object.entries(sc.params || {}).map(([k, v]) => `${k} ${num(v)}`).join(", ") || "defaults";
  const kb = p.plan?.knowledge_base || p.request?.knowledge_base || "?";
  const version = p.plan?.knowledge_base_version;
  const rows = [
    ["Scenario", `${title} (${sc.name})`],
    ["Parameters", params],
    ["Procedure", p.id],
    ["Date", `${new Date(p.created_at || Date.now()).toLocaleString()} (computed); printed ${new Date().toLocaleString()}`],
    ["Knowledge base", `${kb}${version ? `, version ${version}` : ""}`],
    ["Variant", view.many ? `${view.variant.label} (${view.variant.actions} actions)` : "the one procedure"],
    ["Started", state.exec ? clock(state.exec.start) : "________"],
  ];
  fill($("#print-header"), el("p", { class: "print-title", text: "Operation procedure checklist" }),
    el("dl", {}, rows.map(([k, v]) => [el("dt", { text: k }), el("dd", { "data-field": k.toLowerCase().replaceAll(" ", "-"), text: v })])));
}

// ----- trends -----------------------------------------------------------------------------
function signalLabel(tag) {
  const s = state.signals[tag];
  return s ? `${tag}: ${s.description}${s.unit ? ` [${s.unit}]` : ""}` : tag;
}

function trendTags(p) {
  const traj = p.procedure?.trajectories || {};
  const first = traj.proposed || traj.pid;
  return first ? Object.keys(first.signals) : [];
}

// The plan's key tags: the objective's target, the elements moved, what their rules say they
// move, and every tag that crossed a limit; at most MAX_MULTIPLES, those in the trajectories.
function keyTags(p) {
  const have = new Set(trendTags(p));
  const plan = p.plan || {};
  const tags = [p.procedure?.objective?.target,
    ...(plan.goals || []).map((g) => g.tag),
    ...(p.procedure?.elements || []).map((e) => e.tag),
    ...(plan.manipulations || []).flatMap((m) => [m.element, ...(m.side_effects || []).map((x) => x.tag)]),
    ...(p.procedure?.limit_check?.violations || []).map((v) => v.tag)];
  return [...new Set(tags.filter((t) => t && have.has(t)))].slice(0, MAX_MULTIPLES);
}

// Which band a value is in: null (normal), "alarm" or "trip".
function bandOf(sig, y) {
  if (!finite(y)) return null;
  if ((finite(sig.trip_hi) && y > sig.trip_hi) || (finite(sig.trip_lo) && y < sig.trip_lo)) return "trip";
  if ((finite(sig.alarm_hi) && y > sig.alarm_hi) || (finite(sig.alarm_lo) && y < sig.alarm_lo)) return "alarm";
  return null;
}

// One run's series of a tag. A set value the run moves is drawn from the run's own `values`
// (value k applies from minute k on) as a step line, so it lines up with the step list; the
// sampled signal of a set point is the value before that minute's move.
function runSeries(tr, tag, t1) {
  const values = tr.values?.[tag];
  if (Array.isArray(values) && values.length) {
    const data = values.map((y, i) => ({ x: tr.t_min[i], y }));
    const last = data[data.length - 1];
    if (last.x < t1) data.push({ x: t1, y: last.y });
    return { data, stepped: true };
  }
  return { data: tr.t_min.map((x, i) => ({ x, y: tr.signals[tag][i] })), stepped: false };
}

// Where each step of the chosen variant sits on the procedure's line of this tag.
function markerPoints(view, tag, proposed) {
  if (!proposed) return [];
  const yAt = (t) => {
    let y = null;
    for (const q of proposed.data) if (q.x <= t) y = q.y;
    return y;
  };
  return view.steps.filter((s) => finite(s.t_min)).map((s) => ({
    x: Number(s.t_min), y: s.element === tag && isNumber(s.value) ? s.value : yAt(Number(s.t_min)) }));
}

// Datasets of one trend: the runs (abnormal stretches coloured), the step markers, the normal
// value and each alarm/trip limit as a line whose band beyond it is shaded. `unit` goes into
// every label (the legend carries it).
function trendDatasets(view, tag, { runs = RUNS, markers = true } = {}) {
  const sig = state.signals[tag] || {};
  const unit = sig.unit ? ` [${sig.unit}]` : "";
  const datasets = [];
  const t1 = Math.max(1, ...RUNS.flatMap((r) => view.trajectories[r]?.t_min || []));
  const abnormal = (ctx) => {
    const band = bandOf(sig, ctx.p0.parsed.y) || bandOf(sig, ctx.p1.parsed.y);
    return band ? ABNORMAL[band] : undefined;
  };
  let proposed = null;
  for (const run of runs) {
    const tr = view.trajectories[run];
    if (!tr || !tr.signals?.[tag]) continue;
    const style = RUN_STYLE[run];
    const series = runSeries(tr, tag, t1);
    const ds = { label: `${style.label}${unit}`, data: series.data, stepped: series.stepped ? "before" : false, opsynthRun: run,
      opsynthGroup: run, opsynthSetValue: series.stepped, borderColor: style.color, backgroundColor: style.color,
      borderWidth: style.width, borderDash: style.dash, pointRadius: 0, segment: { borderColor: abnormal } };
    if (run === "proposed") proposed = ds;
    datasets.push(ds);
  }
  if (markers && view.steps.length) {
    datasets.push({ label: `${MARKER_STYLE.label} (${view.steps.length})${unit}`, data: markerPoints(view, tag, proposed), showLine: false,
      pointStyle: "triangle", pointRadius: 7, pointHoverRadius: 9, borderColor: MARKER_STYLE.color, backgroundColor: "#ffffff",
      borderWidth: 2, opsynthGroup: "markers", opsynthMarkers: true });
  }
  const flat = (kind, y, extra = {}) => {
    const style = LIMIT_STYLE[kind];
    return { label: `${style.label}${unit}`, data: [{ x: 0, y }, { x: t1, y }], borderColor: style.color, backgroundColor: style.band || style.color,
      borderWidth: style.width, borderDash: style.dash, pointRadius: 0, opsynthGroup: kind, opsynthLimit: kind, opsynthValue: y, ...extra };
  };
  if (finite(sig.normal)) datasets.push(flat("normal", sig.normal, { fill: false }));
  for (const side of ["lo", "hi"]) {
    const alarm = sig[`alarm_${side}`];
    const trip = sig[`trip_${side}`];
    const edge = side === "hi" ? "end" : "start";
    if (finite(alarm)) datasets.push(flat("alarm", alarm, { fill: finite(trip) ? { value: trip } : edge, opsynthSide: side }));
    if (finite(trip)) datasets.push(flat("trip", trip, { fill: edge, opsynthSide: side }));
  }
  // one legend entry per group, naming the values
  for (const kind of ["normal", "alarm", "trip"]) {
    const values = datasets.filter((d) => d.opsynthLimit === kind).map((d) => d.opsynthValue);
    for (const d of datasets) if (d.opsynthLimit === kind) d.label = `${LIMIT_STYLE[kind].label} ${values.map(num).join(" / ")}${unit}`;
  }
  return { datasets, t1, sig, unit };
}

function trendOptions(tag, t1, sig, { small = false } = {}) {
  return {
    parsing: false,
    interaction: { mode: "nearest", axis: "x", intersect: false },
    scales: {
      x: { type: "linear", min: 0, max: t1, title: { display: !small, text: "minutes after the procedure start" }, ticks: small ? { maxTicksLimit: 4 } : {} },
      y: { title: { display: !small, text: `${tag}${sig.unit ? ` [${sig.unit}]` : ""}` }, ticks: small ? { maxTicksLimit: 4 } : {} },
    },
    plugins: {
      legend: { display: false }, // the HTML legend below the heading is the keyboard-usable one
      tooltip: { filter: (item) => item.dataset.opsynthRun !== undefined || item.dataset.opsynthMarkers,
        callbacks: { title: (items) => `t+${items[0]?.parsed.x} min`, label: (item) => `${item.dataset.label}: ${num(item.parsed.y)}${sig.unit ? ` ${sig.unit}` : ""}` } },
    },
  };
}

function legendSwatch(d) {
  const ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("width", "44");
  svg.setAttribute("height", "16");
  svg.setAttribute("aria-hidden", "true");
  svg.setAttribute("class", "swatch");
  if (d.opsynthLimit && d.opsynthLimit !== "normal") {
    const band = document.createElementNS(ns, "rect");
    for (const [k, v] of Object.entries({ x: 0, y: 0, width: 44, height: 8, fill: d.backgroundColor })) band.setAttribute(k, String(v));
    svg.append(band);
  }
  if (d.opsynthMarkers) {
    const tri = document.createElementNS(ns, "polygon");
    for (const [k, v] of Object.entries({ points: "22,2 29,14 15,14", fill: "#ffffff", stroke: d.borderColor, "stroke-width": 2 })) tri.setAttribute(k, String(v));
    svg.append(tri);
    return svg;
  }
  const line = document.createElementNS(ns, "line");
  const attrs = { x1: 0, y1: 8, x2: 44, y2: 8, stroke: d.borderColor, "stroke-width": Math.min(4, d.borderWidth || 2) };
  if (d.borderDash?.length) attrs["stroke-dasharray"] = d.borderDash.join(" ");
  for (const [k, v] of Object.entries(attrs)) line.setAttribute(k, String(v));
  svg.append(line);
  return svg;
}

// A legend of buttons (Tab, Enter/Space) that hide and show a group of series.
function renderLegend(chart, datasets) {
  const groups = [];
  for (const d of datasets) if (!groups.some((g) => g.key === d.opsynthGroup)) groups.push({ key: d.opsynthGroup, first: d });
  fill($("#trend-legend"), ...groups.map((g) => {
    const button = el("button", { type: "button", class: "legend-item", "data-group": g.key, "aria-pressed": "true" },
      legendSwatch(g.first), el("span", { text: g.first.label }));
    button.addEventListener("click", () => {
      const visible = button.getAttribute("aria-pressed") !== "true";
      button.setAttribute("aria-pressed", String(visible));
      if (!chart) return;
      chart.data.datasets.forEach((d, i) => {
        if (d.opsynthGroup === g.key) chart.setDatasetVisibility(i, visible);
      });
      chart.update();
    });
    return el("li", {}, button);
  }));
}

// The trend as numbers: one row per minute, the value each run holds then.
function renderTrendTable(datasets, t1, tag, sig) {
  const runs = datasets.filter((d) => d.opsynthRun);
  const at = (d, t) => {
    let y = null;
    for (const q of d.data) if (q.x <= t + 1e-9) y = q.y;
    return y;
  };
  const unit = sig.unit ? ` [${sig.unit}]` : "";
  const table = $("#trend-table");
  const short = { proposed: "Procedure", pid: "PID alone", oracle: "Oracle" };
  table.querySelector("caption")?.remove();
  table.prepend(el("caption", { text: `${tag}${unit}, minute by minute` }));
  fill(table.querySelector("thead"), el("tr", {}, el("th", { scope: "col", text: "Minute" }),
    runs.map((d) => el("th", { scope: "col", text: short[d.opsynthRun] }))));
  const minutes = Array.from({ length: Math.floor(t1) + 1 }, (_, i) => i);
  fill(table.querySelector("tbody"), ...minutes.map((t) => el("tr", {}, el("th", { scope: "row", text: `t+${t}` }),
    runs.map((d) => {
      const y = at(d, t);
      const band = bandOf(sig, y);
      return el("td", { class: band ? `abnormal ${band}` : null, text: `${valueOf(tag, y)}${band ? ` (${band})` : ""}` });
    }))));
}

function renderTrend(p, tag) {
  const view = viewOf(p);
  const { datasets, t1, sig } = trendDatasets(view, tag);
  const startMin = p.procedure?.scenario?.params?.start_min;
  $("#trend-caption").textContent = `${sig.description || tag}, simulated for the ${num(t1)} minutes from the procedure start`
    + `${finite(startMin) ? ` (${num(startMin)} min after the onset of the malfunction)` : ""}; PID alone keeps every set point at normal.`
    + " Triangles mark the steps; shaded: the alarm and trip bands.";
  state.trend = makeChart($("#trend-chart"), { type: "line", data: { datasets }, options: trendOptions(tag, t1, sig) });
  renderLegend(state.trend, datasets);
  renderTrendTable(datasets, t1, tag, sig);
  document.querySelectorAll("#multiples .multiple").forEach((f) => f.classList.toggle("selected", f.dataset.tag === tag));
}

// Small multiples: the procedure and PID alone on each of the plan's key tags.
function renderMultiples(p) {
  for (const c of state.multiples) c.destroy();
  state.multiples = [];
  const view = viewOf(p);
  const tags = keyTags(p);
  $("#multiples-title").hidden = tags.length === 0;
  fill($("#multiples"), ...tags.map((tag) => {
    const sig = state.signals[tag] || {};
    const canvas = el("canvas", { role: "img", "aria-label": `${tag}: the procedure against PID alone, with its alarm and trip bands` });
    const figure = el("figure", { class: "multiple", "data-tag": tag },
      el("figcaption", {}, el("button", { type: "button", class: "link-button", "data-tag": tag,
        text: `${tag}${sig.unit ? ` [${sig.unit}]` : ""}`, "aria-label": `Show ${tag} in the trend above`,
        onclick: () => {
          $("#trend-tag").value = tag;
          renderTrend(p, tag);
          $("#trend-chart").scrollIntoView({ block: "nearest" });
        } })),
      el("div", { class: "chart-box small" }, canvas));
    return figure;
  }));
  for (const figure of document.querySelectorAll("#multiples .multiple")) {
    const tag = figure.dataset.tag;
    const { datasets, t1, sig } = trendDatasets(view, tag, { runs: ["proposed", "pid"], markers: false });
    const chart = makeChart(figure.querySelector("canvas"), { type: "line", data: { datasets }, options: trendOptions(tag, t1, sig, { small: true }) });
    if (chart) state.multiples.push(chart);
  }
}

function renderViolations(p) {
  const list = p.procedure?.limit_check?.violations || [];
  const kindOf = (v) => (String(v.kind).startsWith("trip") ? "trip" : "alarm");
  fill($("#limit-violations"), ...list.map((v) => el("li", { class: `abnormal ${kindOf(v)}` },
    `${crossingText(v)} (worst ${num(v.worst)}${state.signals[v.tag]?.unit ? ` ${state.signals[v.tag].unit}` : ""}).`)));
}

// ----- figures ----------------------------------------------------------------------------
function marginText(k) {
  if (!finite(k.limit_margin)) return "—";
  const where = k.limit_margin_tag ? ` to ${k.limit_margin_tag} ${words(k.limit_margin_kind)}` : "";
  return Number(k.limit_margin) < 0 ? `${pct(k.limit_margin)}: crossed${where}` : `${pct(k.limit_margin)}${where}`;
}

// The figures in plant words: what crosses which limit when, where each run settles, rewards.
function renderKpiWords(p, view) {
  const k = view.kpis;
  const obj = p.procedure?.objective || {};
  const target = view.target;
  const unit = state.signals[target]?.unit ? ` ${state.signals[target].unit}` : "";
  const episode = (view.trajectories.proposed?.reward?.per_step || []).length || 30;
  const lines = [];
  for (const v of p.procedure?.limit_check?.violations || []) {
    if (view.many && v.run === "proposed") continue; // the variant's own check is not in the API
    lines.push(el("li", { class: `abnormal ${String(v.kind).startsWith("trip") ? "trip" : "alarm"}`, text: `${crossingText(v)}.` }));
  }
  for (const run of RUNS) {
    const row = k[run];
    if (!row) continue;
    const label = RUN_STYLE[run].label;
    const band = finite(obj.settle_band) ? `±${valueOf(target, obj.settle_band)}${unit} of ${valueOf(target, obj.normal)}${unit}` : "its band";
    const settle = row.settle_min === null || row.settle_min === undefined
      ? `${target} is not back within ${band} by t+${episode} min`
      : `${target} is back within ${band} from t+${row.settle_min} min`;
    const margin = finite(row.limit_margin)
      ? Number(row.limit_margin) < 0
        ? el("span", { class: "abnormal alarm", text: `goes past ${row.limit_margin_tag} ${words(row.limit_margin_kind)} (margin ${pct(row.limit_margin)})` })
        : `keeps ${pct(row.limit_margin)} of its margin to the nearest limit (${row.limit_margin_tag} ${words(row.limit_margin_kind)})`
      : null;
    lines.push(el("li", { "data-run": run }, el("strong", { text: `${label}: ` }), `${settle}; peak deviation ${num(row.peak_deviation)}${unit}`,
      margin ? ["; ", margin] : null, row.tripped ? ["; ", el("span", { class: "abnormal trip", text: `TRIPS${finite(row.trip_min) ? ` at t+${row.trip_min} min` : ""}` })] : null,
      `; reward ${fixed(row.reward, 2)} of ${episode}.`));
  }
  fill($("#kpi-words"), ...lines);
}

function renderKpis(p) {
  const view = viewOf(p);
  const k = view.kpis;
  const unit = state.signals[view.target]?.unit || "";
  const episode = (run) => (view.trajectories?.[run]?.reward?.per_step || []).length || 30;
  const heads = ["Run", "Reward", "Settles at", "Peak deviation", "Limit margin"];
  fill($("#kpis tbody"), ...RUNS.map((r) => {
    const row = k[r];
    if (!row) return el("tr", {}, el("th", { scope: "row", text: RUN_STYLE[r].label }), el("td", { colspan: 4,
      text: p.comparisons === "pending" ? "oracle comparison pending" : p.comparisons === "unavailable" ? "unavailable" : "not computed for this procedure" }));
    return el("tr", { "data-run": r },
      el("th", { scope: "row", "data-label": heads[0], text: RUN_STYLE[r].label }),
      el("td", { "data-label": heads[1], text: `${fixed(row.reward, 2)} of ${episode(r)}` }),
      el("td", { "data-label": heads[2], text: row.settle_min === null || row.settle_min === undefined ? "not settled" : `t+${row.settle_min} min` }),
      el("td", { "data-label": heads[3], text: `${num(row.peak_deviation)} ${unit}`.trim() }),
      el("td", { "data-label": heads[4], class: finite(row.limit_margin) && row.limit_margin < 0 ? "abnormal alarm" : "",
        text: `${marginText(row)}${row.tripped ? " · TRIPPED" : ""}` }));
  }));
  renderKpiWords(p, view);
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
  // the oracle follows a procedure answered first (ProcedurePublic.comparisons)
  if (p.comparisons === "pending") parts.push("Oracle comparison pending: it is added here once the oracle has run (seconds on the feed section, minutes on the whole plant).");
  if (p.comparisons === "unavailable") parts.push("Oracle comparison unavailable (its worker stopped first); the procedure stands.");
  fill(box, el("strong", { text: parts[0] }), " ", parts.slice(1).join(" "),
    typeof r === "object" && r.trained_by
      ? el("span", {}, " Trained by ", el("a", { href: `#${r.trained_by}`, text: `procedure ${short(r.trained_by)}` }), ".")
      : null);
  box.hidden = false;
}

// Draw a finished procedure: the action card first, then the steps, the trends, the figures.
// A variant is kept by its name across redraws: the comparisons that follow an answer may
// reorder and extend the list (a reused policy's search, the oracle's own steps).
function variantIndex(p, name, fallback) {
  const i = name == null ? -1 : variantsOf(p).findIndex((v) => v.name === name);
  return i >= 0 ? i : fallback;
}

function renderResult(p, { keepVariant = false } = {}) {
  const before = state.shownProcedure;
  const fresh = before?.id !== p.id;
  const shownName = fresh ? null : variantsOf(before)[state.variant]?.name;
  state.shownProcedure = p;
  if (fresh) {
    state.exec = loadExec(p.id);
    state.variant = state.exec ? variantIndex(p, state.exec.variantName, state.exec.variant) : defaultVariant(variantsOf(p));
  } else if (!keepVariant && state.exec) {
    state.variant = variantIndex(p, state.exec.variantName, state.exec.variant);
  } else {
    state.variant = variantIndex(p, shownName, state.variant);
  }
  if (state.exec && state.exec.variant !== state.variant) {
    state.exec.variant = state.variant;
    saveExec();
  }
  renderReused(p);
  renderVariants(p);
  renderExecution(p); // the steps, the action card and the print header
  const select = $("#trend-tag");
  const tags = trendTags(p);
  const target = p.procedure?.objective?.target || "PC130.PV";
  const keep = !fresh && tags.includes(select.value) ? select.value : null;
  select.replaceChildren(...tags.map((t) => el("option", { value: t, text: signalLabel(t) })));
  select.value = keep || (tags.includes(target) ? target : tags[0]);
  select.onchange = () => renderTrend(p, select.value);
  renderMultiples(p);
  if (tags.length) renderTrend(p, select.value);
  renderViolations(p);
  renderKpis(p);
  $("#execute").onclick = () => startExecution(p);
  $("#export-json").onclick = () => download(`${exportName(p)}.json`, "application/json", procedureJSON(p));
  $("#export-csv").onclick = () => download(`${exportName(p)}.csv`, "text/csv", procedureCSV(p));
  $("#print").onclick = () => {
    renderPrintHeader(p);
    window.print();
  };
  if (!state.ticker) state.ticker = setInterval(tick, 1000);
}

// ----- export -----------------------------------------------------------------------------
function exportName(p) {
  const v = viewOf(p).variant;
  return `procedure-${p.request?.scenario?.name || "scenario"}-${short(p.id)}${v.name ? `-${v.name}` : ""}`;
}

function csvField(v) {
  const s = v === null || v === undefined ? "" : String(v);
  return /[",\r\n]/.test(s) ? `"${s.replaceAll('"', '""')}"` : s;
}

// The steps on screen (the chosen variant's) as CSV, full precision.
export function procedureCSV(p) {
  const rows = [["t_min", "action", "element", "value", "unit", "change", "mode", "note"]];
  for (const s of viewOf(p).steps) {
    const action = s.action || "move";
    rows.push([s.t_min, action, s.element, action === "mode" ? s.mode ?? s.value : s.value, s.unit || "", s.change, s.mode ?? "", s.note || ""]);
  }
  return `${rows.map((r) => r.map(csvField).join(",")).join("\r\n")}\r\n`;
}

export function procedureJSON(p) {
  const proc = p.procedure || {};
  const view = viewOf(p);
  return JSON.stringify({
    id: p.id,
    created_at: p.created_at,
    scenario: proc.scenario || p.request?.scenario,
    knowledge_base: p.request?.knowledge_base,
    knowledge_base_version: p.plan?.knowledge_base_version ?? null,
    objective: proc.objective,
    elements: proc.elements,
    variant: view.variant.name,
    steps: view.steps,
    kpis: view.kpis,
    limit_check: proc.limit_check,
    variants: proc.variants ?? null,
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
      : el("p", { text: "every reading inside its normal band." }),
    obs.frozen?.length
      ? el("p", { class: "frozen" }, "frozen (flat while the plant moves): ",
        obs.frozen.map((t, i) => [i ? ", " : "", el("span", { class: "mono", text: t }), reading(t)]))
      : null,
    obs.forecast ? el("p", { class: "forecast", text: obs.forecast.text }) : null);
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
          if (err.status === 401) showServerErrors(err);
          train.after(el("p", { class: "error", text: err.status === 401 ? `${err.message}: enter the API token in the form, then try again` : err.message }));
        } finally {
          train.disabled = false;
        }
      } });
    parts.push(train);
  }
  return parts;
}

// The service wants a token (401): ask for it where the question was asked, keep it for the
// tab's session (as the form does) and ask again.
function tokenPrompt(answer, err, retry) {
  const id = `${answer.id}-token`;
  const input = el("input", { id, type: "password", autocomplete: "off", class: "token-input", value: token() });
  const again = () => {
    sessionStorage.setItem(TOKEN_KEY, input.value.trim());
    $("#token-box").hidden = false;
    $("#token").value = input.value.trim();
    retry();
  };
  input.addEventListener("keydown", (ev) => {
    if (ev.key === "Enter") again();
  });
  fill(answer,
    el("p", { class: "error", text: `The service asks for an API token: ${err.message}` }),
    el("label", { for: id, text: "API token" }), input,
    el("button", { type: "button", class: "secondary ask-again", text: "Ask again with this token", onclick: again }));
  input.focus();
}

function alternativeBlock(p, kb, a) {
  const answerId = `why-not-${a.element.replace(/[^A-Za-z0-9_-]/g, "_")}`;
  const answer = el("div", { class: "why-not-answer", id: answerId, "aria-live": "polite", hidden: true });
  const ask = async () => {
    button.disabled = true;
    fill(answer, el("p", { text: "Asking the planner…" }));
    answer.hidden = false;
    try {
      const w = await api("POST", `/procedures/${encodeURIComponent(p.id)}/why-not`, { element: a.element });
      fill(answer, ...whyNotAnswer(p, a, w));
    } catch (err) {
      if (err.status === 401) tokenPrompt(answer, err, ask);
      else fill(answer, el("p", { class: "error", text: err.message }));
    } finally {
      button.disabled = false;
    }
  };
  const button = el("button", { type: "button", class: "secondary why-not", "data-element": a.element, "aria-controls": answerId,
    text: `Why not ${a.element}?`, onclick: ask });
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
  if (id && id !== "content") {
    state.scrollOnShow = true; // a link or the address bar named it: show it, not the form
    openProcedure(id);
  }
}

async function start() {
  setupCharts();
  $("#request-form").addEventListener("submit", submitRequest);
  $("#scenario").addEventListener("change", () => { clearErrors(); renderParams(); });
  for (const id of ["#timesteps", "#wall-time"]) $(id).addEventListener("input", renderBudget);
  renderBudget();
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
  state.signalTables[""] = Object.fromEntries(signals.map((s) => [s.tag, s]));
  state.signals = state.signalTables[""];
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
