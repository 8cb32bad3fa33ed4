// pnpy view: draws the frames the server sends (live: server-sent events; replay: /api/frame?at=K).
// The state of the page is window.pnpyView (the plan, the last frame, how many frames were drawn).
"use strict";

const SVG_NS = "http://www.w3.org/2000/svg";
const view = { info: null, frame: null, frames: 0, nodes: {}, places: {}, transitions: {}, firedStep: -1,
               playing: false, timer: null, plansDrawn: [], switching: null, pending: null, weeksSeen: [],
               unknown: {} };
window.pnpyView = view;

function $(id) { return document.getElementById(id); }

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function svgEl(tag, attrs, text) {
  const e = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function seconds(x) { return x === null || x === undefined ? "–" : x.toFixed(1); }

function tokensText(n) { return n <= 3 ? "\u25cf".repeat(n) : String(n); }

// -- the drawing ------------------------------------------------------------------------------

// name: one of the plans the server lists (a study's tours run several); none: the server's own
async function loadPlan(name) {
  const query = name ? "?name=" + encodeURIComponent(name) : "";
  const answer = await fetch("/api/plan" + query);
  if (!answer.ok) throw new Error("no plan " + name);
  const info = await answer.json();
  const svg = info.svg ? await (await fetch("/plan.svg" + query)).text() : null;
  view.info = info;
  view.nodes = {}; view.places = {}; view.transitions = {}; view.firedStep = -1;
  if (info.plan) view.plansDrawn.push(info.plan);
  $("plan-name").textContent = info.plan ? info.plan + (info.source ? " (" + info.source + ")" : "") : "";
  $("mode").textContent = info.mode;
  for (const p of info.places) view.places[p.node] = p;
  for (const t of info.transitions) view.transitions[t.node] = t;
  const net = $("net");
  if (svg) {
    net.innerHTML = svg;
    widen(net.querySelector("svg"), 26);
    for (const g of net.querySelectorAll("g.node")) {
      const title = g.querySelector("title");
      const name = title ? title.textContent.trim() : "";
      const item = view.places[name] || view.transitions[name];
      if (!item) continue;
      g.dataset.id = item.id;
      g.dataset.kind = view.places[name] ? "place" : "transition";
      view.nodes[g.dataset.kind + ":" + item.id] = g;
    }
  } else {
    net.innerHTML = "";
    net.appendChild(el("p", { class: "note" }, "No drawing (Graphviz's dot is missing, or the log's plan file was not found): " +
                                               "the marking is listed below."));
    net.appendChild(el("ul", { id: "marking-list" }));
  }
}

// a plan the server does not know: its marking as a list
function noDrawing(name) {
  view.info = { ...view.info, plan: name, places: [], transitions: [], svg: false };
  view.nodes = {};
  $("plan-name").textContent = name;
  $("net").replaceChildren(el("p", { class: "note" }, "No drawing of plan " + name + ": the marking is listed below."),
                           el("ul", { id: "marking-list" }));
}

// room above and below the drawing for the token counts and the action labels the page adds
function widen(svg, margin) {
  const box = (svg.getAttribute("viewBox") || "").split(/[\s,]+/).map(parseFloat);
  if (box.length !== 4 || box.some(isNaN)) return;
  svg.setAttribute("viewBox", [box[0], box[1] - margin, box[2], box[3] + 2 * margin].join(" "));
  svg.setAttribute("height", (box[3] + 2 * margin) + "pt");
}

function nodeLabel(g, cls, text) {
  let label = g.querySelector("text." + cls);
  if (text === null) { if (label) label.remove(); return; }
  if (!label) {
    const shape = g.querySelector("ellipse");
    if (!shape) return;
    const cx = parseFloat(shape.getAttribute("cx")), cy = parseFloat(shape.getAttribute("cy"));
    const ry = parseFloat(shape.getAttribute("ry"));
    const dy = cls === "tokens" ? -ry - 5 : ry + 12;
    label = svgEl("text", { class: cls, x: cx, y: cy + dy, "text-anchor": "middle" });
    g.appendChild(label);
  }
  label.textContent = text;
}

function drawNet(frame) {
  const marking = frame.marking || {};
  const active = {};
  for (const r of frame.running || []) if (r.plan === frame.plan) active[r.place] = r;
  for (const p of view.info.places) {
    const g = view.nodes["place:" + p.id];
    if (!g) continue;
    const n = marking[p.id] || 0;
    g.classList.toggle("marked", n > 0);
    nodeLabel(g, "tokens", n > 0 ? tokensText(n) : null);
    const r = active[p.id];
    g.classList.toggle("active", !!r);
    nodeLabel(g, "active-label", r ? r.action + " " + seconds(r.elapsed) + " s" : null);
  }
  const list = $("marking-list");
  if (list) {
    list.replaceChildren(...Object.entries(marking).map(([id, n]) => el("li", { "data-place": id }, id + ": " + n)));
  }
  // transitions fired since the last frame drawn flash and fade out (replay: the step shown)
  const fired = frame.fired || [];
  const since = frame.mode === "replay" ? frame.step - 1 : view.firedStep;
  for (const [tid, step] of fired) {
    if (step <= since) continue;
    const g = view.nodes["transition:" + tid];
    if (!g) continue;
    g.classList.remove("fired");
    void g.getBoundingClientRect();  // restart the animation
    g.classList.add("fired");
  }
  if (fired.length) view.firedStep = Math.max(view.firedStep, ...fired.map((f) => f[1]));
}

// -- the panels -------------------------------------------------------------------------------

function drawRunning(frame) {
  const items = (frame.running || []).map((r) =>
    el("li", { "data-action": r.action, "data-place": r.place },
       r.action + " (" + (r.plan !== frame.plan ? r.plan + ": " : "") + (r.place || "?") + ") " + seconds(r.elapsed) + " s"));
  if (!items.length) items.push(el("li", { class: "none" }, frame.result ? "none: the run ended" : "none"));
  $("running").replaceChildren(...items);
}

function drawEvents(frame) {
  $("events").replaceChildren(...(frame.events || []).map((e) => {
    const li = el("li", { class: e.kind, "data-kind": e.kind });
    li.appendChild(el("span", { class: "kind" }, e.kind));
    li.appendChild(document.createTextNode(" " + e.text + " (step " + e.step + (e.t !== null ? ", " + seconds(e.t) + " s" : "") + ")"));
    return li;
  }));
}

function drawEngagement(frame) {
  const chart = $("engagement");
  const W = 320, H = 140, left = 44;
  const records = frame.engagement || [];
  const parts = [];
  const y = (v) => H - v * H;
  for (const [level, [lo, hi]] of Object.entries(view.info.levels)) {
    parts.push(svgEl("rect", { class: "band-" + level, x: 0, y: y(hi), width: W, height: y(lo) - y(hi) }));
    parts.push(svgEl("text", { class: "band-label", x: 2, y: y(hi) + 10 }, level));
  }
  let known = records.filter((r) => r.mean !== null && r.mean !== undefined);
  const samples = frame.samples;
  if (samples && frame.t !== null) {  // a study: the signal of the last minutes, the means over it
    const t1 = frame.t, t0 = t1 - frame.window;
    const x = (t) => left + (W - left - 4) * (Math.max(t, t0) - t0) / (t1 - t0);
    let path = "", last = null;
    for (const [t, v] of samples) {  // a gap (no face in view, between tours) breaks the line
      if (v === null) { last = null; continue; }
      path += (last === null || t - last > 5 ? " M" : " L") + x(t).toFixed(1) + " " + y(v).toFixed(1);
      last = t;
    }
    path = path.trim();
    if (path) parts.push(svgEl("path", { class: "signal", d: path }));
    parts.push(svgEl("text", { class: "band-label", x: W - 2, y: H - 2, "text-anchor": "end" },
                     "last " + Math.round(frame.window / 60) + " min: " + samples.length + " samples"));
    known = known.filter((r) => r.ended_at >= t0);
    for (const r of known) {
      parts.push(svgEl("line", { class: "mean-line", x1: x(r.started_at), x2: Math.max(x(r.ended_at), x(r.started_at) + 2),
                                 y1: y(r.mean), y2: y(r.mean) }));
    }
    known = [];
  }
  if (known.length) {
    const t0 = Math.min(...known.map((r) => r.started_at));
    const t1 = Math.max(...known.map((r) => r.ended_at), t0 + 1e-9);
    const x = (t) => left + (W - left - 4) * (t - t0) / (t1 - t0);
    for (const r of known) {
      parts.push(svgEl("line", { class: "mean-line", x1: x(r.started_at), x2: Math.max(x(r.ended_at), x(r.started_at) + 2),
                                 y1: y(r.mean), y2: y(r.mean) }));
      parts.push(svgEl("circle", { class: "mean-dot", cx: x(r.ended_at), cy: y(r.mean), r: 2.5 },));
    }
  }
  chart.replaceChildren(...parts);
  const rows = records.slice(-12).reverse().map((r) => {
    const tr = el("tr", { "data-action": r.action });
    tr.appendChild(el("td", {}, r.action));
    tr.appendChild(el("td", {}, r.mean === null || r.mean === undefined ? "–" : r.mean.toFixed(2)));
    tr.appendChild(el("td", {}, r.level || "no sample"));
    return tr;
  });
  if (!rows.length) rows.push(el("tr", {}, "no ActionEngagement event yet"));
  $("means").querySelector("tbody").replaceChildren(...rows);
}

// -- a study: its weekly figures, and the choices -------------------------------------------

const PHASE_COLOURS = ["#607d8b", "#1565c0", "#2e7d32", "#8e24aa", "#ef6c00", "#00838f"];

function weeklyPlot(svg, weeks, key, top, colour, label) {
  const W = 600, H = 110, left = 34, bottom = 14;
  const parts = [];
  const y = (v) => H - bottom - (H - bottom - 6) * v / top;
  for (const f of [0, 0.5, 1]) {
    parts.push(svgEl("line", { class: "grid", x1: left, x2: W, y1: y(f * top), y2: y(f * top) }));
    parts.push(svgEl("text", { class: "axis", x: left - 3, y: y(f * top) + 3, "text-anchor": "end" },
                     key === "completion_rate" ? Math.round(100 * f * top) + "%" : (f * top).toFixed(1)));
  }
  const n = Math.max(weeks.length, 8), step = (W - left) / n;
  weeks.forEach((w, i) => {
    const v = w[key];
    if (v === null || v === undefined) return;
    parts.push(svgEl("rect", { class: "week", "data-week": w.week, "data-phase": w.phase, fill: colour(w.phase),
                               x: left + i * step + 1, width: Math.max(step - 2, 1), y: y(v), height: y(0) - y(v) },));
  });
  parts.push(svgEl("text", { class: "axis", x: left, y: H - 2 }, label + " (week " + (weeks.length ? weeks[0].week : 0) +
                   " to " + (weeks.length ? weeks[weeks.length - 1].week : 0) + ")"));
  svg.replaceChildren(...parts);
}

function drawStudy(frame) {
  const study = frame.study;
  $("study-panel").hidden = !study;
  document.body.classList.toggle("study", !!study);
  if (!study) return;
  const names = Object.keys(study.phases);
  const colour = (phase) => PHASE_COLOURS[Math.max(0, names.indexOf(phase)) % PHASE_COLOURS.length];
  const explored = study.admissible ? study.explored + " of " + study.admissible + " admissible pairs" : study.explored + " pairs";
  $("study-status").textContent = "tour " + study.tours + " of " + study.total + (study.ended ? " (the study ended)" : "") +
    " · phase " + (study.phase || "–") + " (policy " + (study.policy || "–") + ") · explored " + explored +
    (frame.unseen_runs ? " · tours not drawn: " + frame.unseen_runs : "");
  const weeks = study.weeks;
  const top = Math.max(1, ...weeks.map((w) => w.exhibits_mean || 0));
  weeklyPlot($("weekly-exhibits"), weeks, "exhibits_mean", Math.ceil(top), colour, "exhibits described per tour, by week");
  weeklyPlot($("weekly-completion"), weeks, "completion_rate", 1, colour, "full-tour completion, by week");
  if (view.weeksSeen[view.weeksSeen.length - 1] !== weeks.length) view.weeksSeen.push(weeks.length);
  const rows = names.map((name) => {
    const p = study.phases[name];
    const tr = el("tr", { "data-phase": name });
    const key = el("td", {});
    key.appendChild(el("span", { class: "swatch", style: "background:" + colour(name) }));
    key.appendChild(document.createTextNode(name));
    tr.appendChild(key);
    tr.appendChild(el("td", {}, String(p.tours)));
    tr.appendChild(el("td", {}, p.exhibits_mean === null ? "–" : p.exhibits_mean.toFixed(2)));
    tr.appendChild(el("td", {}, p.completion_rate === null ? "–" : (100 * p.completion_rate).toFixed(1) + "%"));
    return tr;
  });
  $("phases").querySelector("tbody").replaceChildren(...rows);
}

function number(x, digits) { return x === null || x === undefined ? "–" : x.toFixed(digits); }

function drawChoices(frame) {
  const choices = frame.choices || [];
  $("choices-panel").hidden = !choices.length;
  $("choices").replaceChildren(...choices.map((c) => {
    const li = el("li", { "data-policy": c.policy, "data-taken": c.taken });
    li.appendChild(el("div", { class: "choice-head" }, c.plan + " h=" + c.h + " · " + c.policy + " took " + c.taken +
                      " (" + seconds(c.t) + " s)"));
    if (c.state) li.appendChild(el("div", { class: "state" }, c.state));
    const table = el("table", { class: "options" });
    const head = el("tr", {});
    for (const h of ["C_s", "Q", "bonus", "N"]) head.appendChild(el("th", {}, h));
    table.appendChild(head);
    for (const o of c.options) {
      const tr = el("tr", { class: o.action === c.taken ? "taken" : "", "data-action": o.action });
      tr.appendChild(el("td", {}, (o.action === c.taken ? "\u2192 " : "") + o.action));
      tr.appendChild(el("td", {}, number(o.q, 2)));
      tr.appendChild(el("td", {}, o.q !== null && o.bonus === null ? "untried" : number(o.bonus, 2)));
      tr.appendChild(el("td", {}, number(o.count, o.count !== null && o.count % 1 ? 1 : 0)));
      table.appendChild(tr);
    }
    li.appendChild(table);
    return li;
  }));
}

function drawEpisode(frame) {
  const ep = frame.episode;
  $("episode-panel").hidden = !ep;
  document.body.classList.toggle("episode", !!ep);
  if (!ep) return;
  $("episode-title").textContent = (ep.index + 1) + " of " + ep.count + " (id " + ep.id + ", " + ep.plan + ", policy " +
    ep.policy + (ep.phase ? ", phase " + ep.phase : "") + (ep.week !== null && ep.week !== undefined ? ", week " + ep.week : "") +
    ", " + (ep.outcome || "no outcome") + ")";
  $("episode-prev").disabled = ep.index === 0;
  $("episode-next").disabled = ep.index === ep.count - 1;
  const rows = ep.steps.map((s, k) => {
    const tr = el("tr", { class: k === ep.current ? "current" : "", "data-h": s.h, "data-action": s.action });
    for (const text of [String(s.h), s.state, s.action, s.reward.toFixed(3), s.policy, seconds(s.t)]) tr.appendChild(el("td", {}, text));
    return tr;
  });
  if (!rows.length) rows.push(el("tr", {}, "no step"));
  $("episode-steps").querySelector("tbody").replaceChildren(...rows);
}

function draw(frame) {
  if (frame.plan && frame.plan !== view.info.plan && view.unknown[frame.plan]) noDrawing(frame.plan);
  if (frame.plan && frame.plan !== view.info.plan) {
    view.pending = frame;  // another tour's plan: draw it first, then the latest frame
    if (!view.switching) {
      const name = frame.plan;
      view.switching = loadPlan(name).catch(() => { view.unknown[name] = true; noDrawing(name); })
        .then(() => { view.switching = null; if (view.pending) return draw(view.pending); });
    }
    return view.switching;  // settled once the latest frame is drawn on the new plan
  }
  view.pending = null;
  view.frame = frame;
  view.frames += 1;
  $("step").textContent = frame.step;
  $("clock").textContent = seconds(frame.t);
  const result = $("result");
  result.textContent = frame.result ? frame.result.result + ": " + frame.result.outcome : "";
  result.className = frame.result ? frame.result.result : "";
  const unseen = frame.unseen_steps || 0, frames = frame.frames_dropped || 0;
  $("dropped").textContent = unseen || frames ? "· not shown: the events of " + unseen + " steps (a fast run), " + frames +
                                                " frames (slow browsers)" : "";
  drawNet(frame);
  drawRunning(frame);
  drawEvents(frame);
  drawEngagement(frame);
  drawStudy(frame);
  drawChoices(frame);
  drawEpisode(frame);
  if (frame.mode === "replay") {
    $("slider").value = frame.position;
    $("position").textContent = "position " + (frame.position + 1) + " of " + frame.positions + ", step " + frame.step;
  }
}

// -- sources ----------------------------------------------------------------------------------

function live() {
  const stream = new EventSource("/api/stream");
  stream.onmessage = (msg) => draw(JSON.parse(msg.data));
  stream.onerror = () => { $("mode").textContent = "live (disconnected: the run or the server ended)"; };
}

async function seek(position) {
  const frame = await (await fetch("/api/frame?at=" + position)).json();
  await draw(frame);
}

function setPlaying(on) {
  view.playing = on;
  $("play").textContent = on ? "Pause" : "Play";
  if (view.timer) { clearTimeout(view.timer); view.timer = null; }
  if (on) tick();
}

async function tick() {
  if (!view.playing) return;
  const at = view.frame ? view.frame.position + 1 : 0;
  if (at >= view.info.positions) { setPlaying(false); return; }
  await seek(at);
  if (at >= view.info.positions - 1) setPlaying(false);  // the end of the log
  else if (view.playing) view.timer = setTimeout(tick, 200);
}

function replay() {
  $("replay").hidden = false;
  const slider = $("slider");
  slider.max = String(view.info.positions - 1);
  slider.addEventListener("input", () => { setPlaying(false); seek(parseInt(slider.value, 10)); });
  $("play").addEventListener("click", () => {
    if (!view.playing && view.frame && view.frame.position >= view.info.positions - 1) seek(0).then(() => setPlaying(true));
    else setPlaying(!view.playing);
  });
  $("episode-prev").addEventListener("click", () => {  // to the previous episode's end, then to its start
    setPlaying(false);
    seek(view.frame.episode.first - 1).then(() => seek(view.frame.episode.first));
  });
  $("episode-next").addEventListener("click", () => {
    setPlaying(false);
    seek(view.frame.episode.first + view.frame.episode.steps.length + 1);
  });
  seek(0);
}

// -- --control: the buttons post a command; the run applies it itself ----------------------------

async function command(body) {
  const answer = await fetch("/api/control", { method: "POST", headers: { "Content-Type": "application/json" },
                                               body: JSON.stringify(body) });
  const text = await answer.text();
  let message = text;
  try { message = JSON.parse(text).message; } catch (e) { /* a plain-text error */ }
  $("control-message").textContent = message;
  view.lastCommand = { status: answer.status, message: message };
}

function controls(info) {
  if (!info.control) return;
  $("control").hidden = false;
  $("stop").addEventListener("click", () => command({ command: "stop" }));
  if (info.control.start) {
    $("start-control").hidden = false;
    $("start").addEventListener("click", () => command({ command: "start", plan: $("plan-spec").value }));
  }
  const names = info.control.policies || [];
  if (names.length) {
    $("policy-control").hidden = false;
    for (const name of names) $("policy").appendChild(el("option", { value: name }, name));
    $("set-policy").addEventListener("click", () => command({ command: "policy", policy: $("policy").value }));
  }
}

loadPlan().then(() => { controls(view.info); return view.info.mode === "replay" ? replay() : live(); });
