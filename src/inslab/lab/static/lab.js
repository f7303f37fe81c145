// The inslab lab page: builds the scenario from the panels, runs it through the JSON API,
// draws the errors with plotly. Every input carries data-key="<config key>"; the server checks
// the scenario with the same code as the command line and its message is shown as is.
"use strict";

(function () {
  const params = new URLSearchParams(location.search);
  const { LANG, T, fmt } = window.INSLAB_PAGE;  // i18n.js: the page's language, strings, formats
  const DEBOUNCE_MS = 300;
  const COLORS = { a: "#1f77b4", b: "#ff7f0e", c: "#2ca02c", d: "#9467bd", lim: "#d62728", grey: "#7f7f7f" };

  const state = {
    meta: null, tasks: [], runId: 0, lastScenario: null, lastResult: null, lastCompare: null,
    changeAt: null, lastRedrawMs: null, lastComputeMs: null, lastDrawMs: null, timer: null,
    inflight: null, guide: null, redraws: [],
    covId: 0, covTimer: null, covInflight: null, covChangeAt: null, lastCov: null, lastCovRequest: null, covTimes: [],
  };
  window.inslabLab = state;  // for scripts and the browser tests

  const $ = (sel, root = document) => root.querySelector(sel);
  const $$ = (sel, root = document) => Array.from(root.querySelectorAll(sel));
  const g5 = (v) => (v === null || v === undefined ? "—" : Number(v).toPrecision(5).replace(/\.?0+e/, "e").replace(/(\.\d*?)0+$/, "$1").replace(/\.$/, ""));

  // -- API ---------------------------------------------------------------------------------
  async function api(method, path, body, signal) {
    const opt = { method, headers: {}, signal, credentials: "same-origin" };
    if (body !== undefined) {
      opt.headers["Content-Type"] = "application/json";
      opt.body = JSON.stringify(body);
    }
    const r = await fetch(path, opt);
    const ctype = r.headers.get("content-type") || "";
    const data = ctype.includes("application/json") ? await r.json() : await r.text();
    if (!r.ok) {
      const err = new Error(typeof data === "object" && data.error ? data.error : `HTTP ${r.status}`);
      err.key = typeof data === "object" ? data.key : null;
      err.status = r.status;
      throw err;
    }
    return data;
  }
  window.inslabApi = api;  // the one JSON fetch of the page's scripts (upload.js, aided.js)

  // a job with progress: POST /api/jobs?wait=..., then poll
  async function job(req, onProgress, signal) {
    let st = await api("POST", "api/jobs?wait=1", req, signal);
    while (st.state === "queued" || st.state === "running") {
      if (onProgress) onProgress(st);
      st = await api("GET", `api/jobs/${st.id}?wait=0.3`, undefined, signal);
    }
    if (st.state !== "done") {
      const err = new Error(st.error || st.state);
      err.key = st.key;
      throw err;
    }
    return st;
  }

  // -- i18n ----------------------------------------------------------------------------------
  function translate() {
    document.documentElement.lang = LANG;
    document.title = T.title;
    $$("[data-i18n]").forEach((el) => { if (T[el.dataset.i18n]) el.textContent = T[el.dataset.i18n]; });
    $$("[data-lang]").forEach((a) => {
      const p = new URLSearchParams(location.search);
      p.set("lang", a.dataset.lang);
      a.href = "?" + p.toString();
      a.classList.toggle("active", a.dataset.lang === LANG);
    });
  }

  // -- panels ----------------------------------------------------------------------------------
  function buildChoices() {
    $$("select[data-choices]").forEach((sel) => {
      const name = sel.dataset.choices;
      const list = name === "bool" ? [true, false] : state.meta.choices[name];
      sel.innerHTML = "";
      list.forEach((v) => {
        const o = document.createElement("option");
        o.value = JSON.stringify(v);
        o.textContent = typeof v === "boolean" ? (v ? T.yes : T.no) + ` (${v})` : String(v);
        sel.appendChild(o);
      });
    });
  }

  function buildFactors() {
    const box = $("#factors");
    box.innerHTML = "";
    state.meta.factors.forEach((f) => {
      const div = document.createElement("div");
      div.className = "factor";
      div.dataset.factor = f.key;
      const title = LANG === "ru" ? f.title_ru : f.title;  // the registry's titles (inslab.errors)
      div.innerHTML = `<div class="factor-title"><span class="num">${f.number}</span> <code>${f.key}</code> ` +
        `<span class="ftitle"></span> <span class="unit">[${f.unit}]</span></div><div class="comps"></div>`;
      $(".ftitle", div).textContent = title;
      const comps = $(".comps", div);
      for (let i = 0; i < f.size; i++) {
        const inp = document.createElement("input");
        inp.dataset.key = f.size === 1 ? `errors.${f.key}` : `errors.${f.key}[${i}]`;
        inp.dataset.unit = f.unit;
        inp.title = inp.dataset.key + ` [${f.unit}]`;
        inp.placeholder = `0 ${f.unit}`;
        comps.appendChild(inp);
      }
      box.appendChild(div);
    });
  }

  // the [noise] table: one row per key, one input per axis (data-key="noise.gyro_arw[0]")
  function buildNoise() {
    const body = $("#noise-body");
    body.innerHTML = "";
    state.meta.noise.forEach((n) => {
      const tr = document.createElement("tr");
      tr.dataset.noise = n.key;
      tr.innerHTML = `<th><span class="ntitle"></span> <code>${n.key}</code> <span class="unit">[${n.unit}]</span></th>`;
      $(".ntitle", tr).textContent = T.noise_titles[n.key] || n.key;
      for (let i = 0; i < 3; i++) {
        const td = document.createElement("td");
        if (i < n.size) {
          const inp = document.createElement("input");
          inp.dataset.key = `noise.${n.key}[${i}]`;
          inp.dataset.unit = n.unit;
          inp.title = inp.dataset.key + ` [${n.unit}]`;
          inp.placeholder = n.default[i];
          td.appendChild(inp);
        }
        tr.appendChild(td);
      }
      body.appendChild(tr);
    });
  }

  // a [noise] key given for some axes only: the others get their defaults (0, or the default
  // correlation time), so the table the server gets is complete
  function completeNoise(raw) {
    if (!raw.noise) return;
    state.meta.noise.forEach((n) => {
      const v = raw.noise[n.key];
      if (!Array.isArray(v)) return;
      for (let i = 0; i < n.size; i++) if (v[i] === undefined || v[i] === null) v[i] = n.default[i];
    });
  }

  function legRow(i, leg) {
    const tr = document.createElement("tr");
    tr.innerHTML = `<td>${i + 1}</td>` + ["duration", "speed", "turn", "climb_rate"].map((k) =>
      `<td><input data-key="motion.legs[${i}].${k}" data-unit="${{ duration: "s", speed: "m/s", turn: "deg", climb_rate: "m/s" }[k]}"></td>`).join("") +
      `<td><button type="button" data-action="remove-leg" data-leg="${i}">×</button></td>`;
    ["duration", "speed", "turn", "climb_rate"].forEach((k) => {
      $(`[data-key="motion.legs[${i}].${k}"]`, tr).value = leg && leg[k] !== undefined ? leg[k] : "";
    });
    return tr;
  }

  function setLegs(legs) {
    const body = $("#legs-body");
    body.innerHTML = "";
    (legs || []).forEach((leg, i) => body.appendChild(legRow(i, leg)));
  }

  function currentLegs() {
    return $$("#legs-body tr").map((tr) => {
      const leg = {};
      $$("input", tr).forEach((inp) => { leg[inp.dataset.key.split(".").pop()] = inp.value; });
      return leg;
    });
  }

  // put a scenario (TOML structure) into the panels
  function setScenario(raw) {
    $$("[data-key]").forEach((el) => {
      if (el.dataset.key.startsWith("motion.legs[")) return;
      let v = getPath(raw, el.dataset.key);
      const nm = el.dataset.key.match(/^noise\.(\w+)\[\d\]$/);
      if (nm && raw.noise && typeof raw.noise[nm[1]] === "string") v = raw.noise[nm[1]];  // one value for every axis
      if (el.tagName === "SELECT") {
        const def = { "run.integrator": "rectangle", "motion.kind": "parked", "earth.model": "WGS84",
          "model.earth": "same", "model.coriolis": true, "model.gravity_projection": true,
          "model.inverse_radii": "exact", "model.platform": "small_angle", "system.kind": "orthodromic" }[el.dataset.key];
        const want = JSON.stringify(v === undefined ? def : v);
        if (!Array.from(el.options).some((o) => o.value === want)) {
          const o = document.createElement("option");
          o.value = want;
          o.textContent = String(v);
          el.appendChild(o);
        }
        el.value = want;
      } else {
        el.value = v === undefined || v === null ? "" : (typeof v === "string" ? v : JSON.stringify(v));
      }
    });
    setLegs(getPath(raw, "motion.legs") || []);
    showRelevant();
  }

  function getPath(obj, key) {
    const parts = key.replace(/\[(\d+)\]/g, ".$1").split(".");
    let o = obj;
    for (const p of parts) {
      if (o === null || o === undefined || typeof o !== "object") return undefined;
      o = o[p];
    }
    return o;
  }

  function setPath(obj, key, value) {
    const parts = key.replace(/\[(\d+)\]/g, ".$1").split(".");
    let o = obj;
    parts.forEach((p, k) => {
      const last = k === parts.length - 1;
      const nextIsIndex = !last && /^\d+$/.test(parts[k + 1]);
      if (last) { o[p] = value; return; }
      if (o[p] === undefined) o[p] = nextIsIndex ? [] : {};
      o = o[p];
    });
  }

  // a bare number is taken in the unit shown next to the input
  function withUnit(text, unit) {
    const t = text.trim();
    if (unit && /^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(t)) return `${t} ${unit}`;
    return t;
  }

  function relevant(el) {
    const kind = JSON.parse($('[data-key="motion.kind"]').value);
    const lab = el.closest("[data-motion]");
    if (lab && !lab.dataset.motion.split(" ").includes(kind)) return false;
    const e = el.closest("[data-earth]");
    if (e && JSON.parse($('[data-key="earth.model"]').value) !== e.dataset.earth) return false;
    const m = el.closest("[data-model-earth]");
    if (m && JSON.parse($('[data-key="model.earth"]').value) !== m.dataset.modelEarth) return false;
    return true;
  }

  function showRelevant() {
    const val = (key) => JSON.parse($(`[data-key="${key}"]`).value);
    const kind = val("motion.kind"), earth = val("earth.model"), mearth = val("model.earth");
    $$("[data-motion]").forEach((el) => { el.hidden = !el.dataset.motion.split(" ").includes(kind); });
    $$("[data-earth]").forEach((el) => { el.hidden = earth !== el.dataset.earth; });
    $$("[data-model-earth]").forEach((el) => { el.hidden = mearth !== el.dataset.modelEarth; });
  }

  // the scenario of the panels, in the TOML's structure
  function scenario() {
    const raw = {};
    $$("[data-key]").forEach((el) => {
      const key = el.dataset.key;
      if (!relevant(el)) return;
      if (el.tagName === "SELECT") { setPath(raw, key, JSON.parse(el.value)); return; }
      let v = el.value.trim();
      if (key.startsWith("errors.")) {
        if (v === "") v = `0 ${el.dataset.unit}`;
      } else if (v === "") {
        return;
      }
      setPath(raw, key, withUnit(v, el.dataset.unit));
    });
    if (raw.motion && raw.motion.legs) raw.motion.legs = raw.motion.legs.filter((l) => l && Object.keys(l).length);
    completeNoise(raw);
    if (window.inslabUpload) window.inslabUpload.complete(raw);  // an uploaded track (upload.js)
    return raw;
  }

  // -- running ---------------------------------------------------------------------------------
  function setStatus(text, progress) {
    $("#status-text").textContent = text;
    const bar = $("#progress");
    bar.hidden = progress === undefined || progress === null;
    if (!bar.hidden) bar.value = progress;
  }

  function showError(err, box = $("#error")) {
    $$("[data-key].invalid").forEach((el) => el.classList.remove("invalid"));
    if (!err) { box.hidden = true; box.textContent = ""; return; }
    box.hidden = false;
    box.textContent = err.message;
    if (err.key) {
      const el = $(`[data-key="${CSS.escape(err.key)}"]`);
      if (el) el.classList.add("invalid");
    }
  }

  function scheduleRun() {
    state.changeAt = performance.now();
    if (!$('[data-action="live"]').checked) return;
    clearTimeout(state.timer);
    state.timer = setTimeout(run, DEBOUNCE_MS);
  }

  async function run() {
    clearTimeout(state.timer);
    if (state.inflight) state.inflight.abort();
    const ctrl = new AbortController();
    state.inflight = ctrl;
    const raw = scenario();
    const overlay = $('[data-action="overlay"]').checked;
    const id = ++state.runId;
    const t0 = performance.now();
    document.body.dataset.state = "running";
    setStatus(T.running, 0);
    try {
      const sim = await job({ kind: "simulate", scenario: raw }, (st) => setStatus(T.running, st.progress), ctrl.signal);
      let cmp = null;
      if (overlay) cmp = (await job({ kind: "compare", scenario: raw }, (st) => setStatus(T.running, st.progress), ctrl.signal)).result;
      if (id !== state.runId) return;
      const t1 = performance.now();
      showError(null);
      state.lastScenario = raw;
      state.lastResult = sim.result;
      state.lastCompare = cmp;
      // the Lab tab's plots are drawn when it is shown (a run made from the Covariance tab draws there)
      if ($("#view-lab").hidden) state.pendingDraw = [sim.result, cmp, raw];
      else { state.pendingDraw = null; draw(sim.result, cmp, raw); }
      if (state.lastCov && !state.covInflight) drawCov();  // the direct run over the envelopes (else drawn with them)
      const t2 = performance.now();
      state.lastComputeMs = t1 - t0;
      state.lastDrawMs = t2 - t1;
      if (state.changeAt !== null) {
        state.lastRedrawMs = t2 - state.changeAt;
        state.redraws.push({ run: id, change_to_redraw_ms: t2 - state.changeAt, compute_ms: t1 - t0, draw_ms: t2 - t1 });
        state.changeAt = null;
      }
      setStatus(fmt(T.done_in, { ms: Math.round(t1 - t0), draw: Math.round(t2 - t1), steps: sim.result.steps, rows: sim.result.rows }));
      document.body.dataset.runId = String(id);
      document.body.dataset.state = "done";
    } catch (err) {
      if (err.name === "AbortError" || id !== state.runId) return;
      showError(err);
      setStatus("");
      document.body.dataset.state = "error";
      document.body.dataset.runId = String(id);
    } finally {
      if (state.inflight === ctrl) state.inflight = null;
    }
  }

  // -- plots -----------------------------------------------------------------------------------
  function timeAxis(t) {
    const hours = t.length && t[t.length - 1] > 7200;
    const k = hours ? 3600 : 60;
    return { x: t.map((v) => v / k), title: hours ? T.time_h : T.time_min };
  }

  function line(x, y, name, meta, color, dash, extra) {
    return Object.assign({ x, y, name, meta, type: "scatter", mode: "lines", line: { color, dash: dash || "solid", width: dash ? 1.4 : 1.8 } }, extra || {});
  }

  function specTraces(res, x, plot) {
    const out = [];
    const spec = res.spec;
    const t0h = spec.series.heading_error_arcmin[0];
    spec.figures.filter((f) => f.plot === plot).forEach((f) => {
      const title = LANG === "ru" ? f.title_ru : f.title_en;
      const common = { legendgroup: "802M", hovertemplate: `${title}: %{y:.4g} ${f.unit}<extra></extra>` };
      const name = `${T.limit}: ${title}`;
      if (f.at_start) {
        const lim = f.limit[0];
        out.push(Object.assign({ x: [x[0], x[0]], y: [-lim, lim], name, meta: `limit.${f.key}`, type: "scatter",
          mode: "markers", marker: { color: COLORS.lim, symbol: "line-ew-open", size: 14 } }, common));
        return;
      }
      if (f.quantity === "position" || f.quantity === "speed") {
        out.push(line(x, f.limit, name, `limit.${f.key}`, COLORS.lim, "dash", common));
      } else {
        // a symmetric band: the + and - lines in one trace (a null between them)
        const centre = f.quantity === "heading_drift" ? t0h : 0;
        const band = (sign) => f.limit.map((v) => (v === null ? null : centre + sign * v));
        if (f.quantity === "attitude") common.visible = "legendonly";  // 0.5 deg: far above the tilt limit
        out.push(line([...x, null, ...x], [...band(1), null, ...band(-1)], name, `limit.${f.key}`, COLORS.lim,
          f.quantity === "heading_drift" ? "dashdot" : "dot", common));
      }
    });
    return out;
  }

  function overlayTraces(cmp, x, names, colors) {
    if (!cmp) return [];
    const out = [];
    names.forEach((n, k) => {
      const lin = cmp.columns[`${n}.linear`];
      const clo = cmp.columns[`${n}.closed`];
      if (lin) out.push(line(x, lin, T.cols[n] + T.lin_suffix, `${n}.linear`, colors[k], "dash"));
      if (clo && clo.some((v) => v !== null)) out.push(line(x, clo, T.cols[n] + T.closed_suffix, `${n}.closed`, colors[k], "dot"));
    });
    return out;
  }

  function layout(title, xt, yt) {
    return { title: { text: title, font: { size: 14 } }, margin: { l: 60, r: 10, t: 36, b: 20 }, height: 340,
      xaxis: { title: { text: xt }, zeroline: false }, yaxis: { title: { text: yt } },
      legend: { orientation: "h", y: -0.3, yanchor: "top", font: { size: 10 } }, hovermode: "x unified" };
  }

  const CONFIG = { responsive: true, displaylogo: false };

  function draw(res, cmp, raw) {
    const c = res.columns;
    const ax = timeAxis(c.t_s);
    const x = ax.x;
    const pos = ["err_north_m", "err_east_m"];
    const vel = ["err_vn_mps", "err_ve_mps"];
    const ang = ["alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"];
    const pal = [COLORS.a, COLORS.b, COLORS.c];
    const direct = (names) => names.map((n, k) => line(x, c[n], T.cols[n], `${n}.direct`, pal[k]));
    Plotly.react("plot-position", [...direct(pos), ...overlayTraces(cmp, x, pos, pal),
      line(x, res.spec.series.radial_m, T.radial, "radial_m", COLORS.grey, "longdash", { visible: "legendonly" }),
      ...specTraces(res, x, "position")], layout(T.pos_title, ax.title, T.pos_unit), CONFIG);
    Plotly.react("plot-velocity", [...direct(vel), ...overlayTraces(cmp, x, vel, pal),
      line(x, res.spec.series.speed_err_mps, T.speed_err, "speed_err_mps", COLORS.grey, "longdash", { visible: "legendonly" }),
      ...specTraces(res, x, "velocity")], layout(T.vel_title, ax.title, T.vel_unit), CONFIG);
    Plotly.react("plot-angles", [...direct(ang), ...overlayTraces(cmp, x, ang, pal),
      line(x, res.spec.series.heading_error_arcmin, T.heading, "heading_error_arcmin", COLORS.d),
      ...specTraces(res, x, "angles")], layout(T.ang_title, ax.title, T.ang_unit), CONFIG);
    drawTrack(res, raw);
    drawTables(res, cmp);
    const w = $("#warnings");
    const warns = [...res.warnings, ...(cmp ? cmp.warnings : [])];
    w.hidden = !warns.length;
    w.innerHTML = "";
    warns.forEach((s) => { const p = document.createElement("p"); p.textContent = s; w.appendChild(p); });
  }

  function drawTrack(res, raw) {
    const kind = raw.motion && raw.motion.kind ? raw.motion.kind : "parked";
    const div = $("#plot-track");
    if (kind === "parked") { div.hidden = true; return; }
    div.hidden = false;
    const c = res.columns;
    const traces = [{ x: c.lon_deg, y: c.lat_deg, name: T.track_ideal, meta: "track", type: "scatter", mode: "lines", line: { color: COLORS.a } },
      { x: [c.lon_deg[0]], y: [c.lat_deg[0]], name: T.start_pt, meta: "start", mode: "markers", type: "scatter", marker: { size: 10, color: COLORS.c } }];
    if ((kind === "route" || kind === "flight") && raw.motion.to) {
      const lat = parseFloat(raw.motion.to.latitude), lon = parseFloat(raw.motion.to.longitude);
      if (isFinite(lat) && isFinite(lon)) traces.push({ x: [lon], y: [lat], name: T.dest_pt, meta: "destination", mode: "markers", type: "scatter", marker: { size: 10, color: COLORS.lim, symbol: "x" } });
    }
    const lay = layout(T.track_title, T.lon_axis, T.lat_axis);
    lay.height = 360;
    lay.hovermode = "closest";
    lay.xaxis = { title: { text: T.lon_axis }, dtick: 10, gridcolor: "#ccc", zeroline: false };
    lay.yaxis = { title: { text: T.lat_axis }, dtick: 10, gridcolor: "#ccc", zeroline: false, scaleanchor: "x", scaleratio: 1 };
    Plotly.react(div, traces, lay, CONFIG);
  }

  function drawTables(res, cmp) {
    const body = $("#summary-table tbody");
    body.innerHTML = "";
    Object.keys(res.summary.final).forEach((n) => {
      const tr = document.createElement("tr");
      tr.dataset.column = n;
      tr.innerHTML = `<td>${T.cols[n] || n}</td><td data-value="${res.summary.final[n]}">${g5(res.summary.final[n])}</td>` +
        `<td data-value="${res.summary.max_abs[n]}">${g5(res.summary.max_abs[n])}</td>`;
      body.appendChild(tr);
    });
    const sb = $("#spec-table tbody");
    sb.innerHTML = "";
    res.spec.figures.forEach((f) => {
      const tr = document.createElement("tr");
      tr.dataset.figure = f.key;
      const ok = f.ratio !== null && f.ratio <= 1;
      tr.className = ok ? "ok" : "bad";
      tr.innerHTML = `<td></td><td data-value="${f.ratio}">${g5(f.ratio)}</td><td>${ok ? T.yes : T.no}</td>`;
      tr.firstChild.textContent = LANG === "ru" ? f.title_ru : f.title_en;
      sb.appendChild(tr);
    });
    const block = $("#compare-block");
    block.hidden = !cmp;
    if (!cmp) return;
    $("#compare-kind").textContent = (cmp.closed_kind ? fmt(T.closed_kind, { kind: cmp.closed_kind }) : T.no_closed) + "; " + T.metric_note;
    const cb = $("#compare-table tbody");
    cb.innerHTML = "";
    Object.entries(cmp.metrics).forEach(([q, row]) => {
      const tr = document.createElement("tr");
      tr.dataset.column = q;
      tr.innerHTML = `<td>${T.cols[q] || q}</td><td data-value="${row.linear}">${g5(row.linear)}</td><td data-value="${row.closed}">${g5(row.closed)}</td>`;
      cb.appendChild(tr);
    });
  }

  // -- downloads -------------------------------------------------------------------------------
  async function download(path, body, filename) {
    try {
      const r = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
      if (!r.ok) { const d = await r.json(); throw Object.assign(new Error(d.error), { key: d.key }); }
      saveBlob(await r.blob(), filename);
      showError(null);
    } catch (err) { showError(err); }
  }

  function saveBlob(blob, filename) {
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = filename;
    document.body.appendChild(a);
    a.click();
    setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
  }

  async function report() {
    const box = $("#report-status");
    box.textContent = fmt(T.report_running, { msg: "…" });
    try {
      const st = await job({ kind: "report", lang: LANG, quick: true }, (s) => {
        box.textContent = fmt(T.report_running, { msg: `${Math.round(100 * s.progress)}% ${s.message}` });
      });
      const name = st.files.find((f) => f.endsWith(".pdf"));
      box.innerHTML = "";
      const a = document.createElement("a");
      a.href = `api/jobs/${st.id}/files/${name}`;
      a.textContent = `${T.report_done}: ${T.report_link}`;
      a.setAttribute("download", name);
      a.dataset.role = "report-link";
      box.appendChild(a);
      a.click();
    } catch (err) { box.textContent = err.message; }
  }

  async function openToml(input) {
    const file = input.files[0];
    if (!file) return;
    try {
      const d = await api("POST", "api/scenario/parse", { toml: await file.text() });
      setScenario(d.scenario);
      showError(null);
      run();
    } catch (err) { showError(err); }
    input.value = "";
  }

  // -- tasks -----------------------------------------------------------------------------------
  function renderTaskList() {
    const ol = $("#task-list");
    ol.innerHTML = "";
    state.tasks.forEach((t) => {
      const li = document.createElement("li");
      li.dataset.task = t.study;
      li.innerHTML = `<h3></h3><p></p><button type="button" data-action="open-task" data-task="${t.study}"></button>`;
      $("h3", li).textContent = `${T.task} ${t.task.join(", ")}: ${t.title}`;
      $("p", li).textContent = t.goal;
      $("button", li).textContent = T.open_task;
      ol.appendChild(li);
    });
  }

  function openTask(name) {
    const t = state.tasks.find((x) => x.study === name);
    if (!t) return;
    state.guide = t;
    showView("lab");
    const g = $("#task-guide");
    g.hidden = false;
    g.dataset.task = name;
    const factorPicker = name === "factors"
      ? `<label>${T.factors}: <select data-role="task-factor">${state.meta.manual_factors.map((f) =>
        `<option value="${f.number}">${f.number}. ${LANG === "ru" ? f.title_ru : f.title_en} (${f.text})</option>`).join("")}</select></label>
         <button type="button" data-action="set-factor">${T.set_factor}</button>`
      : `<button type="button" data-action="load-preset">${T.load_preset}</button>`;
    g.innerHTML = `<button type="button" class="close" data-action="close-task" title="${T.close}">×</button>
      <h2>${T.task} ${t.task.join(", ")}: <span class="t-title"></span></h2>
      <h3>${T.goal}</h3><p class="t-goal"></p>
      <h3>${T.what_to_set}</h3><ol class="t-set"></ol>
      <div class="actions">${factorPicker}
        <button type="button" data-action="run-study">${T.run_study}</button></div>
      ${t.live ? "" : `<p class="hint">${T.study_only}</p>`}
      <h3>${T.what_to_look}</h3><ul class="t-look"></ul>
      <h3>${T.questions}</h3><div class="t-questions"></div>
      <div class="t-study"></div>`;
    $(".t-title", g).textContent = t.title;
    $(".t-goal", g).textContent = t.goal;
    t.set.forEach((s) => { const li = document.createElement("li"); li.textContent = s; $(".t-set", g).appendChild(li); });
    t.look.forEach((s) => { const li = document.createElement("li"); li.textContent = s; $(".t-look", g).appendChild(li); });
    t.questions.forEach((q) => {
      const d = document.createElement("details");
      d.innerHTML = "<summary></summary><p></p>";
      $("summary", d).textContent = `${q.n}. ${q.q}`;
      $("p", d).textContent = q.a;
      $(".t-questions", g).appendChild(d);
    });
    $('[data-action="overlay"]').checked = !!t.compare;
    g.scrollIntoView({ block: "start" });
  }

  async function loadPreset(factor) {
    const t = state.guide;
    if (!t) return;
    const q = factor ? `?factor=${encodeURIComponent(factor)}` : "";
    try {
      setScenario(await api("GET", `api/tasks/${t.study}/preset${q}`));
      showError(null);
      state.changeAt = performance.now();
      await run();
    } catch (err) { showError(err); }
  }

  async function runStudy() {
    const t = state.guide;
    const box = $("#task-guide .t-study");
    box.textContent = T.study_running;
    try {
      const st = await job({ kind: "study", study: t.study, lang: LANG, quick: true }, (s) => {
        box.textContent = `${T.study_running} ${Math.round(s.elapsed_s)} s`;
      });
      const r = st.result;
      box.innerHTML = `<h3>${T.conclusions}</h3><ul class="conclusions"></ul><div class="figures"></div>`;
      r.conclusions.forEach((s) => { const li = document.createElement("li"); li.textContent = s; $(".conclusions", box).appendChild(li); });
      r.figures.forEach((f) => {
        const fig = document.createElement("figure");
        fig.innerHTML = `<img alt="" loading="lazy"><figcaption></figcaption>`;
        $("img", fig).src = `api/jobs/${st.id}/files/${encodeURIComponent(f.name)}`;
        $("figcaption", fig).textContent = f.caption;
        $(".figures", box).appendChild(fig);
      });
      box.dataset.state = "done";
    } catch (err) { box.textContent = err.message; box.dataset.state = "error"; }
  }

  // -- alignment (POST /api/align) -------------------------------------------------------------
  function buildAlignModes() {
    const sel = $("#align-mode");
    (state.meta.choices["alignment.mode"] || []).forEach((m) => {
      const o = document.createElement("option");
      o.value = m; o.textContent = m;
      sel.appendChild(o);
    });
    sel.value = "normal_15";
  }

  function alignScenario() {
    const raw = scenario();
    if (raw.errors) { delete raw.errors.tilt; delete raw.errors.azimuth; }  // replaced by the initial misalignment
    const al = { mode: $("#align-mode").value };
    $$("[data-akey]").forEach((el) => {
      const v = el.value.trim() || "0 arcmin";
      const m = el.dataset.akey.match(/^(\w+)\[(\d)\]$/);
      if (m) { (al[m[1]] = al[m[1]] || [])[+m[2]] = v; } else al[el.dataset.akey] = v;
    });
    raw.alignment = al;
    return raw;
  }

  async function align() {
    const box = $("#align-error"), view = $("#view-align");
    const raw = alignScenario();
    view.dataset.state = "running";
    box.hidden = true;
    try {
      const res = await api("POST", "api/align", raw);
      const c = res.columns, x = c.t_s.map((t) => t / 60);
      const names = ["alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"], labels = ["α_x", "α_y", "α_z"];
      const data = names.map((n, i) => ({ x, y: c[n], name: labels[i], meta: n, mode: "lines", type: "scatter" }));
      if (res.band) {  // with [noise]: the noise-free alignment -+ 2 sigma of the alignment covariance
        names.forEach((n, i) => {
          const b = res.band[n];
          data.push({ x, y: b.hi, name: `${labels[i]} +2σ`, meta: `${n}.hi`, mode: "lines", type: "scatter",
            line: { width: 0 }, showlegend: false, hoverinfo: "skip" });
          data.push({ x, y: b.lo, name: `${labels[i]} ±2σ`, meta: `${n}.lo`, mode: "lines", type: "scatter",
            line: { width: 0 }, fill: "tonexty", fillcolor: ["rgba(31,119,180,0.15)", "rgba(255,127,14,0.15)",
              "rgba(44,160,44,0.15)"][i] });
        });
      }
      Plotly.react("plot-align", data, layout(`${T.align_title}: ${LANG === "ru" ? res.mode.title_ru : res.mode.title_en}`,
        T.align_x, T.align_y), CONFIG);
      const body = $("#align-final tbody");
      body.innerHTML = "";
      Object.entries(res.final).forEach(([k, v]) => {
        const tr = document.createElement("tr");
        tr.dataset.column = k;
        tr.innerHTML = `<th>${k}</th><td data-value="${v}">${g5(v)}</td>`;
        body.appendChild(tr);
      });
      state.lastAlign = raw;
      view.dataset.state = "done";
    } catch (err) {
      box.textContent = err.message;
      box.hidden = false;
      view.dataset.state = "error";
    }
  }

  // -- covariance analysis (POST /api/covariance) ---------------------------------------------
  const COV_PLOTS = [["plot-cov-position", ["err_north_m", "err_east_m"], "cov_pos_title", "pos_unit"],
    ["plot-cov-velocity", ["err_vn_mps", "err_ve_mps"], "cov_vel_title", "vel_unit"],
    ["plot-cov-angles", ["alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"], "cov_ang_title", "ang_unit"]];

  function covVisible() { return !$("#view-cov").hidden; }

  function scheduleCov() {
    state.covChangeAt = performance.now();
    clearTimeout(state.covTimer);
    state.covTimer = setTimeout(covariance, DEBOUNCE_MS);
  }

  async function covariance() {
    clearTimeout(state.covTimer);
    if (state.covInflight) state.covInflight.abort();
    const ctrl = new AbortController();
    state.covInflight = ctrl;
    const view = $("#view-cov"), box = $("#cov-error");
    const raw = scenario();
    const body = { scenario: raw, sigmas: $('[data-action="cov-constants"]').checked ? { errors: raw.errors || {} } : null };
    const id = ++state.covId;
    view.dataset.state = "running";
    $("#cov-status").textContent = T.running;
    const t0 = performance.now();
    try {
      const res = await api("POST", "api/covariance", body, ctrl.signal);
      if (id !== state.covId) return;
      const t1 = performance.now();
      state.lastCov = res;
      state.lastCovRequest = body;
      showError(null, box);
      drawCov();
      const t2 = performance.now();
      state.covTimes.push({ run: id, compute_ms: t1 - t0, draw_ms: t2 - t1,
        change_to_redraw_ms: state.covChangeAt === null ? null : t2 - state.covChangeAt });
      state.covChangeAt = null;
      $("#cov-status").textContent = fmt(T.cov_done, { ms: Math.round(t1 - t0), draw: Math.round(t2 - t1),
        method: res.method, n: res.sources.length });
      view.dataset.runId = String(id);
      view.dataset.state = "done";
      // then the direct run of the same scenario, drawn over the envelopes when it is done
      if (JSON.stringify(raw) !== JSON.stringify(state.lastScenario)) run();
    } catch (err) {
      if (err.name === "AbortError" || id !== state.covId) return;
      showError(err, box);
      $("#cov-status").textContent = "";
      view.dataset.runId = String(id);
      view.dataset.state = "error";
    } finally {
      if (state.covInflight === ctrl) state.covInflight = null;
    }
  }

  function sourceLabel(s) {
    const f = state.meta.factors.find((x) => x.key === s);
    if (f) return `${f.number}. ${LANG === "ru" ? f.title_ru : f.title}`;
    return T.sources[s] || s;
  }

  function drawCov() {
    const res = state.lastCov;
    if (!res) return;
    const c = res.columns;
    const ax = timeAxis(c.t_s);
    const k = c.t_s.length && c.t_s[c.t_s.length - 1] > 7200 ? 3600 : 60;  // the unit timeAxis chose
    // the direct run of the same scenario, when the Lab tab has one
    const same = state.lastResult && JSON.stringify(state.lastScenario) === JSON.stringify(state.lastCovRequest.scenario);
    const d = same ? state.lastResult.columns : null;
    const xd = d ? d.t_s.map((v) => v / k) : null;
    const pal = [COLORS.a, COLORS.b, COLORS.c];
    COV_PLOTS.forEach(([div, names, title, unit]) => {
      const traces = [];
      names.forEach((n, j) => {
        const s2 = c[`${n}.two_sigma`];
        traces.push(line(ax.x, s2, `${T.cols[n]} ±2σ`, `${n}.two_sigma`, pal[j], null, { legendgroup: n }));
        traces.push(line(ax.x, s2.map((v) => (v === null ? null : -v)), `${T.cols[n]} −2σ`, `${n}.minus_two_sigma`,
          pal[j], null, { legendgroup: n, showlegend: false }));
        if (d && d[n]) traces.push(line(xd, d[n], T.cols[n] + T.cov_direct, `${n}.direct`, pal[j], "dot", { legendgroup: n }));
      });
      Plotly.react(div, traces, layout(T[title], ax.title, T[unit]), CONFIG);
    });
    drawBudget();
    const body = $("#cov-table tbody");
    body.innerHTML = "";
    state.meta.covariance_columns.forEach((n) => {
      const s2 = c[`${n}.two_sigma`];
      const last = s2[s2.length - 1];
      const peak = Math.max(...s2.filter((v) => v !== null));
      let top = null, share = 0;
      res.sources.forEach((s) => { const v = res.budget[n][s]; const f = v[v.length - 1]; if (f > share) { share = f; top = s; } });
      const tr = document.createElement("tr");
      tr.dataset.column = n;
      tr.innerHTML = `<td>${T.cols[n] || n}</td><td data-value="${last}">${g5(last)}</td><td data-value="${peak}">${g5(peak)}</td><td data-source="${top || ""}"></td>`;
      tr.lastChild.textContent = top ? `${sourceLabel(top)} (${Math.round(100 * share)} %)` : "—";
      body.appendChild(tr);
    });
  }

  function drawBudget() {
    const res = state.lastCov;
    if (!res) return;
    const col = $("#cov-column").value;
    const c = res.columns;
    const ax = timeAxis(c.t_s);
    const palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
      "#bcbd22", "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d"];
    const traces = res.sources.map((s, i) => ({ x: ax.x, y: res.budget[col][s], name: sourceLabel(s), meta: `budget.${s}`,
      type: "scatter", mode: "lines", stackgroup: "one", line: { width: 0.6, color: palette[i % palette.length] },
      hovertemplate: `${sourceLabel(s)}: %{y:.1%}<extra></extra>` }));
    const lay = layout(fmt(T.cov_budget_title, { col: T.cols[col] || col }), ax.title, T.cov_share);
    lay.yaxis.range = [0, 1];
    lay.height = 380;
    Plotly.react("plot-cov-budget", traces, lay, CONFIG);
  }

  function buildCovColumns() {
    const sel = $("#cov-column");
    state.meta.covariance_columns.forEach((n) => {
      const o = document.createElement("option");
      o.value = n; o.textContent = T.cols[n] || n;
      sel.appendChild(o);
    });
    sel.value = "err_north_m";
  }

  function showView(name) {
    $$(".view").forEach((v) => { v.hidden = v.id !== `view-${name}`; });
    $$("[data-view]").forEach((b) => b.classList.toggle("active", b.dataset.view === name));
    if (name === "lab" && state.pendingDraw) { const p = state.pendingDraw; state.pendingDraw = null; draw(...p); }
    // plots drawn while their view was hidden get the view's width now
    $$(`#view-${name} .plot`).forEach((d) => { if (d.data && !d.hidden) Plotly.Plots.resize(d); });
    if (name === "cov" && !state.lastCov && !state.covInflight) { state.covChangeAt = null; covariance(); }
    // back on the Lab tab after changes made elsewhere (the noise of the Covariance tab): run them
    if (name === "lab" && state.lastScenario && !state.inflight &&
        JSON.stringify(scenario()) !== JSON.stringify(state.lastScenario)) run();
  }

  // -- events ----------------------------------------------------------------------------------
  function wire() {
    document.addEventListener("input", (e) => {
      if (e.target.matches("input[data-key]")) {
        if (covVisible()) scheduleCov(); else scheduleRun();  // the Covariance tab runs the direct run after it
      }
    });
    document.addEventListener("change", (e) => {
      const el = e.target;
      if (el.matches("select[data-key]")) { showRelevant(); if (covVisible()) scheduleCov(); else scheduleRun(); }
      if (el.matches('[data-action="cov-constants"]')) { state.covChangeAt = performance.now(); covariance(); }
      if (el.matches('[data-role="cov-column"]')) drawBudget();
      if (el.matches('[data-action="overlay"]')) { state.changeAt = performance.now(); run(); }
      if (el.matches('[data-action="open-toml"]')) openToml(el);
    });
    document.addEventListener("click", (e) => {
      const el = e.target.closest("[data-action], [data-view]");
      if (!el) return;
      if (el.dataset.view) { showView(el.dataset.view); return; }
      const a = el.dataset.action;
      if (a === "run") { state.changeAt = performance.now(); run(); }
      else if (a === "reset") { setScenario(state.meta.default_scenario); scheduleRun(); }
      else if (a === "zero-factors") { $$('#factors input').forEach((i) => { i.value = `0 ${i.dataset.unit}`; }); scheduleRun(); }
      else if (a === "add-leg") { const legs = currentLegs(); legs.push({ duration: "10 min" }); setLegs(legs); scheduleRun(); }
      else if (a === "remove-leg") { const legs = currentLegs(); legs.splice(+el.dataset.leg, 1); setLegs(legs); scheduleRun(); }
      else if (a === "download-toml") download("api/scenario/toml", scenario(), "scenario.toml");
      else if (a === "download-csv") download("api/simulate/csv", scenario(), "timeseries.csv");
      else if (a === "download-report") report();
      else if (a === "open-task") openTask(el.dataset.task);
      else if (a === "close-task") { $("#task-guide").hidden = true; state.guide = null; }
      else if (a === "load-preset") loadPreset(null);
      else if (a === "set-factor") loadPreset($('[data-role="task-factor"]').value);
      else if (a === "run-study") runStudy();
      else if (a === "align") align();
      else if (a === "covariance") { state.covChangeAt = performance.now(); covariance(); }
    });
  }

  async function init() {
    translate();
    try {
      const [meta, tasks] = await Promise.all([api("GET", "api/meta"), api("GET", `api/tasks?lang=${LANG}`)]);
      state.meta = meta;
      state.tasks = tasks;
      buildChoices();
      buildFactors();
      renderTaskList();
      buildAlignModes();
      buildNoise();
      buildCovColumns();
      setScenario(meta.default_scenario);
      wire();
      document.body.dataset.ready = "1";
      setStatus(T.ready);
      if (params.get("task")) openTask(params.get("task"));
      await run();
    } catch (err) {
      showError(err);
      document.body.dataset.state = "error";
    }
  }

  init();
})();
