// mimic studio: the page. Talks to the studio's JSON API (mimic/studio/api.py), which runs
// mimic's own check, sort, compile, run, translate and report functions; this file only
// shows what they return. Plain JavaScript, no library, no build step.
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  const esc = MimicEditor.escapeHtml;
  const token = new URLSearchParams(location.search).get("token") || "";
  const CHECK_DELAY_MS = 100;  // debounce of the live diagnostics
  const RERUN_DELAY_MS = 150;  // debounce of a slider's re-run

  const S = {
    info: null, name: "deck.deck", saved: "", example: false,
    check: null, summary: null, graph: null, seq: 0, shown: 0,
    result: null, held: [], overrides: {}, zoom: null, running: false, queued: false,
    codeFor: null, translated: null,
    timings: { checks: [], runs: [] },  // read by the benchmark and the browser tests
  };
  window.studio = S;

  // ------------------------------------------------------------------ the API
  async function api(path, body) {
    const options = { method: body === undefined ? "GET" : "POST", headers: { "X-Mimic-Token": token } };
    if (body !== undefined) { options.headers["Content-Type"] = "application/json"; options.body = JSON.stringify(body); }
    let response;
    try { response = await fetch(path, options); } catch (e) { throw new Error("the studio does not answer (was it stopped?)"); }
    const json = (response.headers.get("Content-Type") || "").includes("json");
    const data = json ? await response.json() : await response.text();
    if (!response.ok) throw Object.assign(new Error(json ? data.error : response.statusText), { status: response.status, body: data });
    return data;
  }
  const deckRequest = () => ({ text: editor.value, name: S.name });

  function status(text, where = "status") { $(where).textContent = text; }

  // ------------------------------------------------------------------ the editor and its diagnostics
  let editor, checkTimer = null, lastInput = 0;

  function changed() {
    lastInput = performance.now();
    clearTimeout(checkTimer);
    checkTimer = setTimeout(check, CHECK_DELAY_MS);
    $("tab-sort").classList.add("stale");
  }

  async function check() {
    const seq = ++S.seq, typed = lastInput;
    let result;
    try { result = await api("/api/check", deckRequest()); } catch (e) { return status(e.message); }
    if (seq !== S.seq) return;  // a later check is on its way
    S.check = result;
    editor.setMode(result.dialect, result.card_form);
    editor.setDiagnostics(result.diagnostics);
    showDiagnostics(result);
    $("dialect").textContent = result.dialect === "csmp" ? "CSMP III" : "MIMIC" + (result.card_form ? " · card form" : "");
    if (result.ok) {
      S.summary = result.summary; S.graph = result.graph;
      showSort(); showGraph(); buildValues();
      $("tab-sort").classList.remove("stale");
    }
    if (typed) S.timings.checks.push({ ms: performance.now() - typed, server_ms: result.elapsed_ms });
    S.shown = seq;
    document.body.dataset.checked = String(seq);
    if (active === "code") showCode();
  }

  function showDiagnostics(result) {
    const list = result.diagnostics;
    $("diag-count").textContent = list.length ? `${result.errors} error(s), ${result.warnings} warning(s)` : "none: the deck sorts cleanly";
    $("diag-list").innerHTML = list.map((d, i) =>
      `<li class="${d.severity}" data-i="${i}"><span class="where">${d.line || "-"}:${d.column || "-"}</span> ` +
      `<span class="sev">${d.severity}</span> ${esc(d.message)}` + d.notes.map((n) => `<div class="note">= ${esc(n)}</div>`).join("") + "</li>").join("");
  }

  // ------------------------------------------------------------------ the sort
  const num = (v) => v === null || v === undefined ? "?" : Number(v.toPrecision(6)).toString();
  const stmt = (line, text) => `<div class="stmt" data-line="${line}"><span class="line">${String(line).padStart(4)}</span>  ${esc(text)}</div>`;

  function showSort() {
    const s = S.summary;
    const out = [`<h2>${esc(s.title)}</h2>`];
    const consts = Object.entries(s.constants);
    out.push(`<h3>Constants (${consts.length})</h3><div class="chips">${consts.map(([n, v]) => `<span>${esc(n)} = ${num(v)}</span>`).join("")}</div>`);
    if (s.parameters.length) {
      out.push(`<h3>Runs (${s.parameter_sets.length}): ${s.parameters.map(esc).join(", ")}</h3><table><tr><th>run</th>${s.parameters.map((p) => `<th>${esc(p)}</th>`).join("")}</tr>` +
        s.parameter_sets.map((p, k) => `<tr><td>${k + 1}</td>${s.parameters.map((n) => `<td class="num">${num(p[n])}</td>`).join("")}</tr>`).join("") + "</table>");
    }
    for (const [name, t] of Object.entries(s.tables))
      out.push(`<h3>Table ${esc(name)} (${t.x.length} points)</h3><div class="chips">${t.x.map((x, i) => `<span>(${num(x)}, ${num(t.y[i])})</span>`).join("")}</div>`);
    out.push(`<h3>States (${s.states.length})</h3><table><tr><th>state</th><th>d/dT</th><th>from</th><th>initial value</th><th>line</th></tr>` +
      s.states.map((st) => `<tr class="stmt" data-line="${st.line}"><td><b>${esc(st.name)}</b></td><td class="mono">${esc(st.derivative)}</td><td class="mono">${esc(st.initial)}</td>` +
        `<td class="num">${[...new Set(st.initial_values.map(num))].join(" | ")}</td><td>${st.line}${st.lcv ? ` (while ${esc(st.lcv)})` : ""}</td></tr>`).join("") + "</table>");
    out.push(`<h3>Sorted statements: ${s.order.length} in ${s.levels.length - 1} level(s) after the sources</h3>`);
    out.push(`<div class="level"><h4>level 0: T, constants, parameters, states</h4><div class="chips">${s.levels[0].map((n) => `<span>${esc(n)}</span>`).join("")}</div></div>`);
    for (let k = 1; k < s.levels.length; k++) {
      const here = s.order.filter((a) => a.level === k);
      out.push(`<div class="level"><h4>level ${k}</h4>${here.map((a) => stmt(a.line, `${a.lcv ? a.lcv + ": " : ""}${a.name} = ${a.expr}`)).join("")}</div>`);
    }
    out.push(`<div class="muted small">then the derivatives of the states</div>`);
    const crossings = Object.fromEntries(s.crossings.map((c) => [c.index, c]));
    out.push(`<h3>Switches (${s.switches.length}, ${s.crossings.length} crossing function(s))</h3>`);
    out.push(s.switches.map((w) => stmt(w.line, `[${w.index}] ${w.func} in ${w.statement}: ` +
      (w.crossings.map((i) => `g${i} = ${crossings[i].expr}${crossings[i].time_only ? " (time only)" : ""}`).join("; ") || "follows its logical argument") +
      (w.can_slide ? ", may slide" : ""))).join("") || '<div class="muted">none</div>');
    for (const e of s.events || [])
      out.push(stmt(e.lines[0], `WHEN ${e.condition}: g${e.crossing} = ${crossings[e.crossing].expr} ${e.direction}, then ${e.resets.map((r) => `${r.state} = ${r.expr}`).join(", ")}`));
    for (const f of s.fin) out.push(stmt(f.line, `FIN: the run ends when ${f.variable} reaches ${f.limit}`));
    if ((s.loops || []).length) {
      out.push(`<h3>Implicit loops (${s.loops.length}): solved by Newton on the tear variables</h3>`);
      for (const loop of s.loops)
        out.push(`<div class="level">${esc(JSON.stringify(loop.statements || loop.members || []))}<div>tears: <b>${esc((loop.tears || []).join(", "))}</b></div></div>`);
    }
    $("tab-sort").innerHTML = out.join("");
  }

  // ------------------------------------------------------------------ the block graph
  function showGraph() {
    const svg = $("graph"), g = S.graph;
    if (!g) return;
    const keep = $("graph-constants").checked;
    const nodes = g.nodes.filter((n) => keep || !["constant", "parameter"].includes(n.kind));
    const names = new Set(nodes.map((n) => n.name));
    const edges = g.edges.filter((e) => names.has(e.source) && names.has(e.target));
    // Rows again within each level, so that a graph without the constants is not sparse.
    const byLevel = {};
    for (const n of nodes) (byLevel[n.level] = byLevel[n.level] || []).push(n);
    const pos = {};
    const tallest = Math.max(1, ...Object.values(byLevel).map((m) => m.length));
    const LW = 130, RH = 34;
    for (const [level, members] of Object.entries(byLevel)) {
      members.sort((a, b) => a.y - b.y);
      const off = (tallest - members.length) / 2;
      members.forEach((n, i) => { pos[n.name] = [60 + Number(level) * LW, 30 + (i + off) * RH]; });
    }
    const W = 120 + (Math.max(0, ...nodes.map((n) => n.level))) * LW, H = 60 + tallest * RH;
    svg.setAttribute("width", W); svg.setAttribute("height", H); svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
    const parts = ['<defs><marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="6" markerHeight="6" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#666"/></marker></defs>'];
    for (const e of edges) {
      const [x1, y1] = pos[e.source], [x2, y2] = pos[e.target];
      if (e.feedback) {
        const mx = (x1 + x2) / 2, my = Math.min(y1, y2) - 24;
        parts.push(`<path class="edge" data-s="${esc(e.source)}" data-t="${esc(e.target)}" d="M${x1},${y1 - 10} Q${mx},${my} ${x2},${y2 - 10}" fill="none" stroke="#d62728" stroke-opacity="0.45" stroke-dasharray="4 3" marker-end="url(#arrow)"/>`);
      } else {
        parts.push(`<line class="edge" data-s="${esc(e.source)}" data-t="${esc(e.target)}" x1="${x1 + 36}" y1="${y1}" x2="${x2 - 38}" y2="${y2}" stroke="#555" stroke-opacity="0.35" marker-end="url(#arrow)"/>`);
      }
    }
    for (const n of nodes) {
      const [x, y] = pos[n.name];
      const label = `<text x="${x}" y="${y + 4}" text-anchor="middle" font-size="11" font-family="DejaVu Sans Mono, monospace">${esc(n.name)}</text>` +
        (n.note ? `<text x="${x}" y="${y + 15}" text-anchor="middle" font-size="8" fill="#555">${esc(n.note)}</text>` : "");
      let shape;
      if (n.kind === "state") shape = `<rect x="${x - 34}" y="${y - 12}" width="68" height="26" fill="#9ecae1" stroke="#08306b" stroke-width="1.5"/>`;
      else if (n.kind === "switch") shape = `<polygon points="${x - 38},${y} ${x},${y - 14} ${x + 38},${y} ${x},${y + 14}" fill="#fdae6b" stroke="#a63603"/>`;
      else if (n.kind === "time") shape = `<circle cx="${x}" cy="${y}" r="13" fill="#ddd" stroke="#333"/>`;
      else if (n.kind === "constant") shape = `<rect x="${x - 32}" y="${y - 10}" width="64" height="20" rx="8" fill="white" stroke="#bbb"/>`;
      else if (n.kind === "parameter") shape = `<rect x="${x - 32}" y="${y - 10}" width="64" height="20" rx="8" fill="#e8f0fa" stroke="#1f5fa0"/>`;
      else shape = `<ellipse cx="${x}" cy="${y}" rx="36" ry="12" fill="white" stroke="#333"/>`;
      parts.push(`<g class="node" data-name="${esc(n.name)}" data-line="${n.line}" data-kind="${n.kind}">${shape}${label}</g>`);
    }
    svg.innerHTML = parts.join("");
  }

  function selectNode(nodeEl) {
    const svg = $("graph");
    svg.querySelectorAll(".node.selected").forEach((e) => e.classList.remove("selected"));
    svg.querySelectorAll(".edge.lit").forEach((e) => e.classList.remove("lit"));
    nodeEl.classList.add("selected");
    const name = nodeEl.dataset.name, line = Number(nodeEl.dataset.line);
    svg.querySelectorAll(".edge").forEach((e) => { if (e.dataset.s === name || e.dataset.t === name) e.classList.add("lit"); });
    const card = line ? editor.value.split("\n")[line - 1] : "";
    const reads = S.graph.edges.filter((e) => e.target === name).map((e) => e.source);
    const readBy = S.graph.edges.filter((e) => e.source === name).map((e) => e.target);
    $("graph-card").classList.remove("muted");
    $("graph-card").textContent = (line ? `line ${line}: ${card}\n` : `${name}: ${nodeEl.dataset.kind}\n`) +
      `${name} (${nodeEl.dataset.kind}) reads ${reads.join(", ") || "nothing"}; read by ${readBy.join(", ") || "nothing"}`;
    if (line) editor.goTo(line, 1);
  }

  // ------------------------------------------------------------------ code and translation
  async function showCode() {
    const key = editor.value + S.name;
    if (S.codeFor === key || !S.check || !S.check.ok) {
      if (S.check && !S.check.ok) $("code").textContent = "Fix the deck's errors to see its code.";
      return;
    }
    S.codeFor = key;
    try { $("code").textContent = (await api("/api/code", deckRequest())).source; }
    catch (e) { $("code").textContent = e.message; S.codeFor = null; }
  }

  function translateTarget() { return S.check && S.check.dialect === "csmp" ? "mimic" : "csmp"; }

  async function translate() {
    const to = translateTarget();
    $("translate-direction").textContent = to === "mimic" ? "CSMP III → MIMIC" : "MIMIC → CSMP III";
    try {
      S.translated = await api("/api/translate", { ...deckRequest(), to });
      $("translated").textContent = S.translated.text;
      $("translate-notes").innerHTML = S.translated.notes.map((n) => `<li>${esc(n)}</li>`).join("");
    } catch (e) {
      S.translated = null;
      $("translated").textContent = e.message + (e.body && e.body.diagnostics ? "\n" + e.body.diagnostics.map((d) => `${d.line}:${d.column}: ${d.message}`).join("\n") : "");
    }
  }

  // ------------------------------------------------------------------ values (sliders) and runs
  // A slider spans a tenth of the deck's smallest value to ten times its largest on a log
  // scale (positive values), or +-10 times around others.
  const SLIDER_STEPS = 1000;
  function sliderScale(values) {
    const v = values[0], lo = Math.min(...values), hi = Math.max(...values);
    if (lo > 0) return { log: true, lo: Math.log(lo / 10), hi: Math.log(hi * 10) };
    const span = Math.max(1, 10 * Math.abs(v));
    return { log: false, lo: v - span, hi: v + span };
  }
  const toSlider = (sc, v) => Math.round(((sc.log ? Math.log(Math.max(v, 1e-300)) : v) - sc.lo) / (sc.hi - sc.lo) * SLIDER_STEPS);
  const fromSlider = (sc, k) => { const u = sc.lo + (sc.hi - sc.lo) * k / SLIDER_STEPS; return Number((sc.log ? Math.exp(u) : u).toPrecision(4)); };

  function deckValues(name) {
    const s = S.summary;
    if (s.parameters.includes(name)) return [...new Set(s.parameter_sets.map((p) => p[name]))];
    return [s.constants[name]];
  }

  function buildValues() {
    const s = S.summary, box = $("values");
    const names = [...s.parameters, ...Object.keys(s.constants).filter((n) => !s.parameters.includes(n))];
    const key = names.join(",") + JSON.stringify(s.parameter_sets) + JSON.stringify(s.constants);
    if (box.dataset.key === key) return;
    box.dataset.key = key;
    for (const n of Object.keys(S.overrides)) if (!names.includes(n)) delete S.overrides[n];
    const rows = [];
    if (s.parameters.length) rows.push('<div class="section">PAR: one run per value (a comma list runs several)</div>');
    names.forEach((n, i) => {
      if (i === s.parameters.length) rows.push('<div class="section">CON</div>');
      const par = s.parameters.includes(n);
      rows.push(`<span class="vname ${par ? "par" : ""}">${esc(n)}</span><input type="range" min="0" max="${SLIDER_STEPS}" data-name="${esc(n)}" aria-label="${esc(n)}">` +
        `<input type="text" data-name="${esc(n)}" aria-label="${esc(n)} value">`);
    });
    box.innerHTML = rows.join("");
    names.forEach(showValue);
  }

  function showValue(name) {
    const slider = $("values").querySelector(`input[type=range][data-name="${name}"]`);
    const field = $("values").querySelector(`input[type=text][data-name="${name}"]`);
    if (!slider) return;
    const given = S.overrides[name];
    const values = given === undefined ? deckValues(name) : [].concat(given);
    const sc = sliderScale(deckValues(name));
    slider.value = toSlider(sc, values[0]);
    field.value = values.map(num).join(", ");
    field.classList.toggle("changed", given !== undefined);
  }

  function onSlide(e) {
    const name = e.target.dataset.name;
    S.overrides[name] = fromSlider(sliderScale(deckValues(name)), Number(e.target.value));
    showValue(name);
    scheduleRun(e.type === "change" ? 0 : RERUN_DELAY_MS);
  }

  function onField(e) {
    const name = e.target.dataset.name;
    const values = e.target.value.split(",").map((t) => t.trim()).filter(Boolean).map(Number);
    if (!values.length || values.some((v) => !Number.isFinite(v))) { e.target.classList.add("changed"); return status(`${name}: give a number, or numbers separated by commas`, "run-status"); }
    S.overrides[name] = values.length === 1 ? values[0] : values;
    showValue(name);
    scheduleRun(0);
  }

  let runTimer = null;
  function scheduleRun(delay) { clearTimeout(runTimer); runTimer = setTimeout(run, delay); }

  async function run() {
    if (S.running) { S.queued = true; return; }
    if (S.check && !S.check.ok) return status("The deck has errors: fix them to run it (see the diagnostics).", "run-status");
    S.running = true; $("run").disabled = true; status("running…", "run-status");
    const started = performance.now();
    try {
      const dt = $("dt").value.trim();
      const want = S.result ? [$("xvar").value, ...selectedY()] : [];
      const result = await api("/api/run", { ...deckRequest(), overrides: S.overrides, dt: dt || null, want });
      if (S.result && $("hold").checked) { S.held.unshift(S.result); S.held = S.held.slice(0, 4); }
      if (!$("hold").checked) S.held = [];
      const first = !S.result || S.result.deck !== result.deck || JSON.stringify(S.result.plots) !== JSON.stringify(result.plots);
      S.result = result;
      await showRun(first);
      const ms = performance.now() - started;
      S.timings.runs.push({ ms, server_s: result.elapsed_s, simulate_s: result.simulate_s });
      const failed = result.runs.filter((r) => !r.ok);
      status(`${result.runs.length} run(s) in ${(ms / 1000).toFixed(2)} s` + (failed.length ? `; ${failed.length} failed` : ""), "run-status");
      document.body.dataset.runs = String(S.timings.runs.length);
    } catch (e) {
      status(e.message, "run-status");
      $("limited").hidden = false;
      $("limited").textContent = e.message;
      document.body.dataset.runError = e.message;
    } finally {
      S.running = false; $("run").disabled = false;
      if (S.queued) { S.queued = false; scheduleRun(0); }
    }
  }

  async function showRun(first) {
    const r = S.result;
    const names = ["T", ...r.names.filter((n) => n !== "T")];
    if (first) {
      $("preset").innerHTML = r.plots.map((p, i) => `<option value="${i}">PLO(${p.map(esc).join(", ")})</option>`).join("") + '<option value="custom">any variables…</option>';
      $("xvar").innerHTML = names.map((n) => `<option>${esc(n)}</option>`).join("");
      $("yvars").innerHTML = r.names.filter((n) => n !== "T").map((n) => `<label><input type="checkbox" value="${esc(n)}"> ${esc(n)}</label><br>`).join("");
      S.zoom = null;
      $("preset").value = r.plots.length ? "0" : "custom";
      presetAxes();
    }
    $("window-label").hidden = !r.window;
    if (r.window) $("window-label").lastChild.textContent = ` STP window (${r.window.variable} ${num(r.window.low)} to ${num(r.window.high)})`;
    const notes = [r.limited, ...r.runs.filter((x) => !x.ok).map((x) => `${x.label}: ${x.message}`)].filter(Boolean);
    if (r.stopped.length) notes.unshift(`A limit stopped the run: the studio's run-time limit is ${S.info.limits.run_seconds} s (mimic studio --timeout). What was computed up to there is shown.`);
    $("limited").hidden = !notes.length;
    $("limited").textContent = notes.join("\n");
    $("stats").innerHTML = `<table><tr><th>run</th><th>status</th><th>steps</th><th>rejected</th><th>f-evals</th><th>events</th><th>sliding (s)</th><th>outputs</th><th>wall (s)</th></tr>` +
      r.runs.map((x) => `<tr><td>${esc(x.label)}</td><td>${esc(x.status)}</td><td class="num">${x.stats.steps}</td><td class="num">${x.stats.rejected}</td>` +
        `<td class="num">${x.stats.nfev}</td><td class="num">${x.stats.events}</td><td class="num">${num(x.stats.sliding_time || 0)}</td><td class="num">${x.t.length}</td><td class="num">${num(x.stats.wall_s || 0)}</td></tr>`).join("") + "</table>";
    $("listing").textContent = ""; $("printer").textContent = "";
    await drawPlot();
    showListing();
  }

  // The printed listing and printer plots come when one of them is open (they are long).
  async function showListing() {
    const r = S.result;
    if (!r || S.listed === r.run_id || !document.querySelector("details.printed[open]")) return;
    S.listed = r.run_id;
    try {
      const printed = await api("/api/listing", { run_id: r.run_id });
      $("listing").textContent = printed.listing; $("printer").textContent = printed.printer_plots;
    } catch (e) { S.listed = null; $("listing").textContent = e.message; }
  }

  // Variables the run did not send (only its OUT/PLO ones and those plotted then) are asked for.
  async function fetchMissing(names) {
    const r = S.result;
    const missing = names.filter((n) => n !== "T" && !r.sent.includes(n));
    if (!missing.length) return true;
    try {
      const more = await api("/api/values", { run_id: r.run_id, names: missing });
      more.runs.forEach((values, k) => Object.assign(r.runs[k].values, values));
      r.sent.push(...missing);
      return true;
    } catch (e) { status(e.message, "run-status"); return false; }
  }

  // The x and y of the chosen PLO statement (or, for "any variables", the first table variable).
  function presetAxes() {
    const r = S.result, which = $("preset").value;
    if (which === "custom") {
      $("ychoice").open = true;
      if (!selectedY().length) setY([r.table_names.find((n) => n !== "T") || r.names[0]]);
      return;
    }
    const [x, ...ys] = r.plots[Number(which)];
    $("xvar").value = x;
    setY(ys);
  }
  function applyPreset() { presetAxes(); drawPlot(); }
  const selectedY = () => [...$("yvars").querySelectorAll("input:checked")].map((i) => i.value);
  function setY(list) { $("yvars").querySelectorAll("input").forEach((i) => { i.checked = list.includes(i.value); }); }

  function column(run, name) { return name === "T" ? run.t : run.values[name] || []; }

  async function drawPlot() {
    const r = S.result;
    if (!r) return;
    const x = $("xvar").value, ys = selectedY();
    if (!(await fetchMissing([x, ...ys])) || r !== S.result) return;
    $("ynames").textContent = ys.join(", ") || "(choose)";
    const series = [], events = [], spans = [];
    const results = [r, ...S.held];
    let n = 0;  // runs drawn so far: each run its own colour, the earlier ones after the latest
    results.forEach((res, h) => {
      res.runs.forEach((run) => {
        const colour = MimicPlot.COLOURS[n++ % MimicPlot.COLOURS.length];
        ys.forEach((y, j) => {
          if (!res.sent.includes(y) || (x !== "T" && !res.sent.includes(x))) return;
          series.push({ x: column(run, x), y: column(run, y), colour, dash: h ? "3 3" : MimicPlot.DASHES[j % MimicPlot.DASHES.length],
                        opacity: h ? 0.55 : 1, width: h ? 1.2 : 1.6,
                        label: (ys.length > 1 ? y + ", " : "") + run.label + (h ? " (earlier)" : "") });
        });
        if (!h && x === "T" && $("events").checked) {
          for (const e of run.events) events.push({ x: e[0], colour, label: `${run.label}: g${e[1]} ${e[2]} → ${e[3]} at T = ${num(e[0])}` });
          for (const [a, b] of run.sliding) spans.push({ x0: a, x1: b, colour });
        }
      });
    });
    const w = r.window;
    const clipToWindow = w && w.variable === x && $("window").checked;
    const units = r.units || {};
    MimicPlot.draw($("plot"), {
      series, events, spans,
      xlabel: x + (units[x] ? ` (${units[x]})` : ""), ylabel: ys.join(", ") + (ys.length === 1 && units[ys[0]] ? ` (${units[ys[0]]})` : ""),
      title: `${S.name}: ${ys.join(", ")} against ${x}`,
      xrange: S.zoom ? S.zoom.x : clipToWindow ? [w.low, w.high] : null,
      yrange: S.zoom ? S.zoom.y : null,
      window: w && w.variable === x ? [w.low, w.high] : null,
      onZoom: (z) => { S.zoom = z; drawPlot(); },
    });
    document.body.dataset.plotted = String((Number(document.body.dataset.plotted) || 0) + 1);
  }

  // ------------------------------------------------------------------ files
  function download(blob, filename) {
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob); a.download = filename;
    document.body.appendChild(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }
  const stem = () => S.name.split("/").pop().replace(/\.[^.]*$/, "") || "deck";

  function load(deck) {
    S.name = deck.name; S.example = !!deck.example; S.saved = deck.text;
    $("name").value = deck.name;
    editor.setMode(/\.csmp$/i.test(deck.name) ? "csmp" : "mimic", false);
    editor.value = deck.text;
    S.overrides = {}; S.result = null; S.held = []; S.zoom = null; S.codeFor = null;
    $("values").dataset.key = ""; $("plot").innerHTML = ""; $("stats").innerHTML = ""; $("listing").textContent = ""; $("printer").textContent = "";
    $("translated").textContent = ""; $("translate-notes").innerHTML = "";
    status(deck.example ? `example ${deck.name} (read-only: Save writes a copy into the folder)` : `${deck.name}`);
    lastInput = 0;
    return check();
  }

  async function openChoice(value) {
    if (!value) return;
    if (dirty() && !confirm("The deck has changes that are not saved. Open another one?")) return;
    const [kind, name] = [value.slice(0, 2), value.slice(2)];
    try { await load(await api("/api/open", kind === "e:" ? { example: name } : { name })); }
    catch (e) { status(e.message); }
    if (active === "translate") translate();
  }
  const dirty = () => editor.value !== S.saved && editor.value.trim() !== "";

  function fillOpen() {
    const i = S.info;
    const groups = i.examples.map((g) => `<optgroup label="${esc(g.title)}">${g.decks.map((d) => `<option value="e:${esc(d)}">${esc(d)}</option>`).join("")}</optgroup>`);
    groups.push(`<optgroup label="This folder: ${esc(i.folder)}">${i.decks.map((d) => `<option value="f:${esc(d)}">${esc(d)}</option>`).join("") || "<option disabled>(no decks yet)</option>"}</optgroup>`);
    $("open").innerHTML = '<option value="">Open a deck…</option>' + groups.join("");
  }

  async function save(overwrite = false) {
    const name = $("name").value.trim();
    try {
      const saved = await api("/api/save", { name, text: editor.value, overwrite });
      S.name = saved.name; S.saved = editor.value; S.example = false; S.info.decks = saved.decks; fillOpen();
      status(`saved ${saved.name} (${saved.bytes} bytes) in ${S.info.folder}`);
    } catch (e) {
      if (e.status === 409 && confirm(`${name} exists in the folder. Replace it?`)) return save(true);
      status(e.message);
    }
  }

  // ------------------------------------------------------------------ tabs and wiring
  let active = "run";
  function showTab(name) {
    active = name;
    document.querySelectorAll("#tabs button").forEach((b) => b.classList.toggle("active", b.dataset.tab === name));
    document.querySelectorAll(".tab").forEach((t) => t.classList.toggle("active", t.id === "tab-" + name));
    if (name === "code") showCode();
    if (name === "translate") translate();
    if (name === "run" && S.result) drawPlot();
  }

  async function start() {
    editor = new MimicEditor.Editor($("editor"), { onChange: changed });
    if (!token) { status("This page needs the studio's key: open the address that 'mimic studio' printed."); return; }
    try { S.info = await api("/api/info"); } catch (e) { return status(e.message); }
    editor.words = S.info.words;
    const L = S.info.limits;
    $("footer").textContent = `folder ${S.info.folder} · limits: a deck up to ${Math.round(L.deck_bytes / 1024)} kB, a run up to ${L.run_seconds} s ` +
      `(mimic studio --timeout), ${L.runs} runs and ${L.output_values.toLocaleString("en")} output values per request · mimic ${S.info.version} · only this machine can reach this page`;
    $("limits-text").textContent = `Limits on this studio: ${$("footer").textContent.split("limits: ")[1].split(" · mimic")[0]}. A run stopped by a limit says so above its plot.`;
    fillOpen();
    $("tabs").addEventListener("click", (e) => { if (e.target.dataset.tab) showTab(e.target.dataset.tab); });
    $("open").addEventListener("change", (e) => { const v = e.target.value; e.target.value = ""; openChoice(v); });
    $("new").addEventListener("click", () => { if (!dirty() || confirm("Discard the changes?")) load({ name: "new.deck", text: "/A NEW DECK\n                  END\n" }); });
    $("save").addEventListener("click", () => save());
    $("download").addEventListener("click", () => download(new Blob([editor.value], { type: "text/plain" }), S.name.split("/").pop()));
    $("name").addEventListener("change", (e) => { S.name = e.target.value.trim() || "deck.deck"; changed(); });
    $("run").addEventListener("click", () => run());
    $("values").addEventListener("input", (e) => { if (e.target.type === "range") onSlide(e); });
    $("values").addEventListener("change", (e) => { if (e.target.type === "range") onSlide(e); else onField(e); });
    $("reset").addEventListener("click", () => { S.overrides = {}; $("values").dataset.key = ""; buildValues(); run(); });
    $("preset").addEventListener("change", () => { S.zoom = null; applyPreset(); });
    $("xvar").addEventListener("change", () => { S.zoom = null; $("preset").value = "custom"; drawPlot(); });
    $("yvars").addEventListener("change", () => { S.zoom = null; $("preset").value = "custom"; drawPlot(); });
    $("window").addEventListener("change", () => { S.zoom = null; drawPlot(); });
    $("events").addEventListener("change", drawPlot);
    $("unzoom").addEventListener("click", () => { S.zoom = null; drawPlot(); });
    $("hold").addEventListener("change", () => { if (!$("hold").checked) { S.held = []; drawPlot(); } });
    $("csv").addEventListener("click", () => csv(false));
    $("csv-all").addEventListener("click", () => csv(true));
    $("png").addEventListener("click", () => MimicPlot.toPNG($("plot"), (blob) => download(blob, `${stem()}.png`)));
    $("graph-constants").addEventListener("change", showGraph);
    document.querySelectorAll("details.printed").forEach((d) => d.addEventListener("toggle", showListing));
    $("graph").addEventListener("click", (e) => { const n = e.target.closest(".node"); if (n) selectNode(n); });
    $("translate").addEventListener("click", translate);
    $("translate-open").addEventListener("click", () => {
      if (S.translated && (!dirty() || confirm("Replace the deck in the editor (its changes are not saved)?")))
        load({ name: S.translated.name, text: S.translated.text });
    });
    $("diag-list").addEventListener("click", (e) => {
      const li = e.target.closest("li"); if (!li) return;
      const d = S.check.diagnostics[Number(li.dataset.i)]; editor.goTo(d.line, d.column);
    });
    $("tab-sort").addEventListener("click", (e) => { const s = e.target.closest(".stmt"); if (s) editor.goTo(Number(s.dataset.line), 1); });
    document.addEventListener("keydown", (e) => {
      if ((e.ctrlKey || e.metaKey) && e.key === "Enter") { e.preventDefault(); showTab("run"); run(); }
      if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "s") { e.preventDefault(); save(); }
    });
    window.addEventListener("beforeunload", (e) => { if (dirty()) { e.preventDefault(); e.returnValue = ""; } });
    window.addEventListener("resize", () => { if (active === "run") drawPlot(); });
    const initial = S.info.initial;
    showTab(initial ? "run" : "lesson");
    if (initial) { await load(await api("/api/open", { name: initial })); run(); }
    else await load({ name: "new.deck", text: "" });
    document.body.dataset.ready = "1";
  }

  async function csv(all) {
    if (!S.result) return status("Run the deck first.", "run-status");
    try { download(new Blob([await api("/api/csv", { run_id: S.result.run_id, all, name: S.name })], { type: "text/csv" }), `${stem()}.csv`); }
    catch (e) { status(e.message, "run-status"); }
  }

  start();
})();
