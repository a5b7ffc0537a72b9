// opsynth operator client: plain ES module over the REST API; Chart.js served by opsynth itself.

const $ = (sel) => document.querySelector(sel);
const state = { scenarios: [], signals: {}, current: null, source: null, curve: null, trend: null };
const FINISHED = new Set(["done", "failed", "cancelled"]);
const RUN_STYLE = {
  proposed: { label: "Procedure", color: "#0b5cad", width: 3, dash: [] },
  pid: { label: "PID alone", color: "#a4161a", width: 2, dash: [8, 5] },
  oracle: { label: "Oracle (best possible)", color: "#1b6b2f", width: 2, dash: [2, 3] },
};

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v);
  }
  for (const c of children) if (c !== null && c !== undefined) node.append(c);
  return node;
}

async function api(method, path, body) {
  const init = { method, headers: { Accept: "application/json" } };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const resp = await fetch(path, init);
  const data = await resp.json().catch(() => null);
  if (!resp.ok) {
    const err = new Error(typeof data?.detail === "string" ? data.detail : `HTTP ${resp.status}`);
    err.status = resp.status;
    err.detail = data?.detail;
    throw err;
  }
  return data;
}

const fmt = (v, digits = 3) => (v === null || v === undefined ? "—" : Number(v).toFixed(digits));

// ----- request form --------------------------------------------------------------------
function renderParams() {
  const sc = state.scenarios.find((s) => s.name === $("#scenario").value);
  $("#scenario-description").textContent = sc ? sc.description : "";
  const box = $("#params");
  box.replaceChildren(el("legend", { text: "Scenario parameters" }));
  for (const p of sc ? sc.params : []) {
    const id = `param-${p.name}`;
    box.append(
      el("label", { for: id, text: `${p.name} (${p.min}–${p.max} ${p.unit})` }),
      el("input", { id, name: p.name, type: "number", step: "any", value: p.default,
        min: p.min, max: p.max, "data-param": p.name, "aria-describedby": `error-${id}` }),
      el("p", { class: "hint", text: p.description }),
      el("p", { class: "field-error", id: `error-${id}`, role: "alert" }),
    );
  }
}

function clearErrors() {
  document.querySelectorAll(".field-error").forEach((n) => (n.textContent = ""));
  document.querySelectorAll("[aria-invalid]").forEach((n) => n.removeAttribute("aria-invalid"));
}

function showFieldError(input, message) {
  const box = document.getElementById(`error-${input.id}`);
  input.setAttribute("aria-invalid", "true");
  if (box) box.textContent = message;
}

function showServerErrors(err) {
  if (!Array.isArray(err.detail)) {
    $("#error-form").textContent = err.message;
    return;
  }
  for (const d of err.detail) {
    const loc = (d.loc || []).filter((x) => x !== "body");
    const msg = String(d.msg || "").replace(/^Value error, /, "");
    let input = null;
    if (loc[0] === "training") input = document.getElementById(loc[1] || "timesteps");
    if (loc[0] === "scenario") {
      const named = msg.match(/parameter '([^']+)'/);
      input = named ? document.querySelector(`[data-param="${named[1]}"]`) : null;
    }
    if (input) showFieldError(input, msg);
    else $("#error-form").textContent = `${loc.join(".")}: ${msg}`;
  }
}

async function submitRequest(ev) {
  ev.preventDefault();
  clearErrors();
  const params = {};
  for (const input of document.querySelectorAll("[data-param]")) {
    params[input.dataset.param] = input.value === "" ? null : Number(input.value);
  }
  const body = {
    scenario: { name: $("#scenario").value, params },
    knowledge_base: $("#knowledge-base").value,
    training: { timesteps: Number($("#timesteps").value), seed: Number($("#seed").value) },
  };
  $("#submit").disabled = true;
  try {
    const accepted = await api("POST", "/synthesize", body);
    await loadHistory();
    openProcedure(accepted.id);
  } catch (err) {
    showServerErrors(err);
  } finally {
    $("#submit").disabled = false;
  }
}

// ----- history -------------------------------------------------------------------------
async function loadHistory() {
  const items = await api("GET", "/procedures?limit=50");
  $("#history").replaceChildren(
    ...items.map((p) => {
      const sc = p.scenario || {};
      const params = Object.entries(sc.params || {}).map(([k, v]) => `${k}=${v}`).join(" ");
      const when = new Date(p.created_at).toLocaleString();
      return el("li", {},
        el("button", { type: "button", "data-id": p.id, "aria-current": String(p.id === state.current),
          onclick: () => openProcedure(p.id) },
        el("span", { class: `badge ${p.status}`, text: p.status }),
        `${sc.name || "?"} ${params}`, el("br"), el("small", { text: when })));
    }),
  );
}

// ----- progress ------------------------------------------------------------------------
function setStage(status) {
  const order = ["queued", "planning", "training", "done"];
  const at = order.indexOf(status);
  document.querySelectorAll("#stages li").forEach((li) => {
    const i = order.indexOf(li.dataset.stage);
    li.className = i === at ? "current" : i < at ? "past" : "";
  });
}

function curveChart() {
  if (state.curve) state.curve.destroy();
  state.curve = new Chart($("#curve-chart"), {
    type: "line",
    data: { datasets: [
      { label: "Episode reward (mean)", data: [], borderColor: "#0b5cad", borderWidth: 3, pointRadius: 0 },
      { label: "Evaluation reward", data: [], borderColor: "#5c4300", borderWidth: 2, pointRadius: 2 },
      { label: "Oracle", data: [], borderColor: "#1b6b2f", borderWidth: 2, borderDash: [6, 4], pointRadius: 0 },
    ] },
    options: {
      animation: false, maintainAspectRatio: false, parsing: false,
      scales: { x: { type: "linear", title: { display: true, text: "timesteps" } },
        y: { title: { display: true, text: "cumulative reward" }, suggestedMin: 0 } },
      plugins: { legend: { labels: { font: { size: 15 } } } },
    },
  });
}

function addProgress(data) {
  const c = state.curve;
  if (!c) return;
  if (data.oracle_reward !== undefined) {
    state.oracleReward = data.oracle_reward;
  }
  if (data.timesteps !== undefined) {
    if (data.episode_reward_mean !== null && data.episode_reward_mean !== undefined) {
      c.data.datasets[0].data.push({ x: data.timesteps, y: data.episode_reward_mean });
    }
    if (data.eval_reward !== null && data.eval_reward !== undefined) {
      c.data.datasets[1].data.push({ x: data.timesteps, y: data.eval_reward });
    }
    $("#progress-text").textContent =
      `Training: ${data.timesteps} steps, mean episode reward ${fmt(data.episode_reward_mean, 2)}` +
      (data.elapsed_s !== undefined ? `, ${fmt(data.elapsed_s, 0)} s` : "");
  }
  if (state.oracleReward !== undefined) {
    const xs = c.data.datasets[0].data.map((p) => p.x);
    const xmax = Math.max(1, ...xs);
    c.data.datasets[2].data = [{ x: 0, y: state.oracleReward }, { x: xmax, y: state.oracleReward }];
  }
  c.update();
}

function follow(id) {
  if (state.source) state.source.close();
  const source = new EventSource(`/procedures/${id}/events`);
  state.source = source;
  source.addEventListener("status", (ev) => {
    const e = JSON.parse(ev.data);
    setStage(e.data.status);
    if (e.data.status === "planning") $("#progress-text").textContent = "Diagnosing and choosing the elements to move";
  });
  source.addEventListener("progress", (ev) => addProgress(JSON.parse(ev.data).data));
  source.addEventListener("end", () => {
    source.close();
    if (state.current === id) openProcedure(id);
    loadHistory();
  });
  source.onerror = () => {
    // the browser retries by itself; if the procedure finished meanwhile, show it
    setTimeout(async () => {
      if (state.current !== id) return;
      const p = await api("GET", `/procedures/${id}`).catch(() => null);
      if (p && FINISHED.has(p.status)) { source.close(); openProcedure(id); }
    }, 2000);
  };
}

// ----- result --------------------------------------------------------------------------
function show(section) {
  for (const s of ["#empty", "#progress-panel", "#failure-panel", "#result"]) $(s).hidden = s !== section;
}

async function openProcedure(id) {
  state.current = id;
  document.querySelectorAll("#history button").forEach((b) =>
    b.setAttribute("aria-current", String(b.dataset.id === id)));
  const p = await api("GET", `/procedures/${id}`);
  $("#procedure-id").textContent = id.slice(0, 8);
  if (!FINISHED.has(p.status)) {
    show("#progress-panel");
    setStage(p.status);
    state.oracleReward = undefined;
    curveChart();
    follow(id);
    return;
  }
  if (p.status !== "done") {
    show("#failure-panel");
    $("#failure-text").textContent = `${p.status}: ${p.error || "no reason recorded"}`;
    return;
  }
  show("#result");
  renderResult(p);
  const explanation = await api("GET", `/procedures/${id}/explanation`);
  renderExplanation(p, explanation);
}

function trendTags(p) {
  const traj = p.procedure.trajectories || {};
  const first = traj.proposed || traj.pid;
  return first ? Object.keys(first.signals) : [];
}

function renderTrend(p, tag) {
  const traj = p.procedure.trajectories || {};
  const sig = state.signals[tag] || {};
  const datasets = [];
  for (const run of ["proposed", "pid", "oracle"]) {
    const t = traj[run];
    if (!t || !t.signals[tag]) continue;
    const style = RUN_STYLE[run];
    datasets.push({ label: style.label, data: t.t_min.map((x, i) => ({ x, y: t.signals[tag][i] })),
      borderColor: style.color, borderWidth: style.width, borderDash: style.dash, pointRadius: 0 });
  }
  const t0 = 0;
  const t1 = Math.max(...datasets.flatMap((d) => d.data.map((q) => q.x)), 1);
  const line = (label, y, color, dash) => ({ label, data: [{ x: t0, y }, { x: t1, y }],
    borderColor: color, borderWidth: 1.5, borderDash: dash, pointRadius: 0 });
  if (sig.normal !== undefined) datasets.push(line(`normal ${sig.normal}`, sig.normal, "#39424e", [2, 2]));
  for (const [key, color] of [["alarm_hi", "#c77700"], ["alarm_lo", "#c77700"], ["trip_hi", "#a4161a"], ["trip_lo", "#a4161a"]]) {
    if (sig[key] !== null && sig[key] !== undefined) datasets.push(line(`${key.replace("_", " ")} ${sig[key]}`, sig[key], color, [10, 4]));
  }
  if (state.trend) state.trend.destroy();
  state.trend = new Chart($("#trend-chart"), {
    type: "line",
    data: { datasets },
    options: {
      animation: false, maintainAspectRatio: false, parsing: false,
      scales: { x: { type: "linear", title: { display: true, text: "minutes after the procedure start" } },
        y: { title: { display: true, text: `${tag} [${sig.unit || ""}]` } } },
      plugins: { legend: { labels: { font: { size: 15 } } } },
    },
  });
}

function renderResult(p) {
  const select = $("#trend-tag");
  const tags = trendTags(p);
  const target = p.procedure.objective?.target || "PC130.PV";
  select.replaceChildren(...tags.map((t) => el("option", { value: t, text: t })));
  select.value = tags.includes(target) ? target : tags[0];
  select.onchange = () => renderTrend(p, select.value);
  renderTrend(p, select.value);

  const steps = p.procedure.steps || [];
  $("#procedure-note").textContent = p.procedure.note ||
    `${steps.length} step${steps.length === 1 ? "" : "s"}, from the procedure start (t+0).`;
  $("#steps tbody").replaceChildren(...steps.map((s) => el("tr", {},
    el("td", { text: `t+${s.t_min} min` }), el("td", { text: s.element, class: "mono" }),
    el("td", { text: `${fmt(s.value, 4)} ${s.unit || ""}` }),
    el("td", { text: `${s.change > 0 ? "+" : ""}${fmt(s.change, 4)}` }))));

  const k = p.kpis || {};
  $("#kpis tbody").replaceChildren(...["proposed", "pid", "oracle"].filter((r) => k[r]).map((r) => el("tr", {},
    el("th", { scope: "row", text: RUN_STYLE[r].label }),
    el("td", { text: `${fmt(k[r].reward, 2)} / ${(p.procedure.trajectories?.[r]?.reward?.per_step || []).length || 30}` }),
    el("td", { text: k[r].settle_min === null ? "not settled" : `${k[r].settle_min} min` }),
    el("td", { text: fmt(k[r].peak_deviation, 4) }),
    el("td", { text: k[r].limit_margin === null ? "—" : `${fmt(k[r].limit_margin, 2)} (${k[r].limit_margin_tag || ""})` }))));

  $("#export-json").onclick = () => download(`procedure-${p.id}.json`, "application/json",
    JSON.stringify({ id: p.id, request: p.request, steps, kpis: p.kpis }, null, 2));
  $("#export-csv").onclick = () => download(`procedure-${p.id}.csv`, "text/csv",
    ["t_min,element,value,change,unit", ...steps.map((s) => [s.t_min, s.element, s.value, s.change, s.unit || ""].join(","))].join("\n"));
  $("#print").onclick = () => window.print();
}

function download(name, type, text) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = el("a", { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  URL.revokeObjectURL(url);
}

function citationBlock(kb, c) {
  const href = `/knowledge-bases/${encodeURIComponent(kb)}/documents/${encodeURIComponent(c.document)}#${encodeURIComponent(c.section)}`;
  return el("blockquote", {}, `“${c.excerpt}” `,
    el("a", { href, target: "_blank", rel: "noopener", text: `${c.document} § ${c.section_title || c.section}` }));
}

function ruleChain(kb, rules) {
  return el("ol", { class: "chain" }, ...rules.map((r) => el("li", {},
    el("strong", { text: `${r.rule}: ` }), r.text,
    el("div", { class: "hint", text: `${r.cause} ${r.cause_direction} → ${r.effect} ${r.effect_direction}` }),
    ...(r.citations || []).map((c) => citationBlock(kb, c)))));
}

function renderExplanation(p, e) {
  const kb = p.request.knowledge_base || "vam-feed";
  const obs = Object.entries(e.observations?.qualified || {}).filter(([, d]) => d !== "normal")
    .map(([t, d]) => `${t} ${d}`).join(", ");
  const diag = e.diagnosis || [];
  $("#diagnosis").replaceChildren(
    el("h3", { text: "Diagnosis" }),
    el("p", { text: `Observed ${fmt(e.observations?.at_min, 0)} min after the onset: ${obs || "nothing outside its band"}.` }),
    ...diag.slice(0, 3).map((d) => el("div", {},
      el("p", {}, el("strong", { text: `#${d.rank} ` }), d.causes.map((c) => `${c.title} (${c.root} ${c.direction})`).join(" + ")),
      ...d.causes.flatMap((c) => c.explains.map((x) => el("details", {},
        el("summary", { text: `explains ${x.tag} ${x.direction}` }), ruleChain(kb, x.rules)))))),
    ...(e.discriminators || []).map((x) => el("p", { class: "hint", text: x.text || x.summary || JSON.stringify(x) })),
  );
  const moves = e.manipulations || [];
  $("#choices").replaceChildren(
    el("h3", { text: "What to move and why" }),
    ...(moves.length ? moves.map((m) => el("div", {},
      el("p", {}, el("strong", { text: `Step ${m.step}: ` }),
        m.action === "switch_mode" ? `switch ${m.controller} to ${m.mode}` : `move ${m.element} ${m.direction}`),
      ruleChain(kb, m.because || []))) : [el("p", { text: "No manipulation is needed." })]),
  );
  $("#alternatives").replaceChildren(
    el("h3", { text: "Rejected alternatives" }),
    ...(e.alternatives || []).map((a) => {
      const answer = el("div", { class: "why-not-answer", hidden: "" });
      const button = el("button", { type: "button", class: "secondary why-not", text: `Why not ${a.element}?`,
        onclick: async () => {
          button.disabled = true;
          try {
            const w = await api("POST", `/procedures/${p.id}/why-not`, { element: a.element });
            answer.replaceChildren(el("p", {}, el("strong", { text: w.feasible ? "Possible, but worse: " : "Not possible: " }), w.summary),
              el("ul", {}, ...(w.reasons || []).map((r) => el("li", { text: r }))));
          } catch (err) {
            answer.replaceChildren(el("p", { text: err.message }));
          }
          answer.hidden = false;
          button.disabled = false;
        } });
      return el("div", {}, el("p", {}, el("strong", { class: "mono", text: a.element }), ": ",
        a.rejected_because.map((r) => r.text).join("; ")), button, answer);
    }),
  );
}

// ----- start ---------------------------------------------------------------------------
async function start() {
  const [scenarios, kbs, signals] = await Promise.all([
    api("GET", "/scenarios"), api("GET", "/knowledge-bases"), api("GET", "/signals")]);
  state.scenarios = scenarios;
  for (const s of signals) state.signals[s.tag] = s;
  $("#scenario").replaceChildren(...scenarios.map((s) => el("option", { value: s.name, text: `${s.name}: ${s.title}` })));
  $("#knowledge-base").replaceChildren(...kbs.map((k) => el("option", { value: k.id, text: `${k.id} (${k.title})` })));
  $("#scenario").addEventListener("change", renderParams);
  $("#request-form").addEventListener("submit", submitRequest);
  renderParams();
  await loadHistory();
  const fromHash = location.hash.slice(1);
  if (fromHash) openProcedure(fromHash);
}

window.addEventListener("DOMContentLoaded", () => {
  start().catch((err) => { $("#error-form").textContent = `Cannot reach the service: ${err.message}`; });
});
