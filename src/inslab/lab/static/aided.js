// The Aided tab (issue 23): POST api/aided with a scenario and its [aiding] table built from the
// tab's controls -> the free errors of the direct run, the aided errors and the filter's +-2 sigma
// band, drawn with plotly, and the 802M figures. The scenario is the tab's default (GET
// api/aided/default: a 2 h cruise of a degraded INS) or the Lab tab's (its factors as the
// filter's prior 1 sigma, the factors 5-13 estimated). Every control carries
// data-aidkey="aiding.<key>": a refused value is marked by the key the server names.
"use strict";

(function () {
  const { LANG, T, fmt, g4 } = window.INSLAB_PAGE;  // i18n.js: the page's language, strings, formats
  const DEBOUNCE_MS = 300;
  const PAL = ["#1f77b4", "#ff7f0e", "#2ca02c"];
  const BAND = ["rgba(31,119,180,0.18)", "rgba(255,127,14,0.18)", "rgba(44,160,44,0.18)"];
  const GREY = "#7f7f7f", LIM = "#d62728";
  const STREAMS = ["position_fix", "doppler", "zupt"];
  const $ = (sel) => document.querySelector(sel);
  const $$ = (sel) => Array.from(document.querySelectorAll(sel));
  const CONFIG = { responsive: true, displaylogo: false };
  // the defaults of the streams the default scenario does not switch on
  const OFF = { doppler: { interval: "60 s", sigma: "0.1 m/s", scale_sigma: "500 ppm" },
    zupt: { interval: "60 s", sigma: "0.005 m/s" } };

  const st = { base: null, meta: null, id: 0, timer: null, inflight: null, last: null, lastBody: null,
    changeAt: null, times: [] };
  window.inslabAided = st;  // for scripts and the browser tests

  const api = window.inslabApi;  // lab.js: JSON in and out, a refusal thrown with its message and key

  const withUnit = (v, unit) => (/^[+\-−]?(\d|\.\d)[\d.eE+\-]*$/.test(v) && unit ? `${v} ${unit}` : v);

  function fill(aiding) {
    $('[data-aidkey="aiding.feedback"]').value = aiding.feedback || "closed_loop";
    STREAMS.forEach((s) => {
      const t = aiding[s] || OFF[s] || {};
      $(`[data-aid-on="${s}"]`).checked = !!aiding[s];
      $$(`[data-aidkey^="aiding.${s}."]`).forEach((el) => { el.value = t[el.dataset.aidkey.split(".")[2]] || ""; });
    });
  }

  // the Lab tab's scenario with its factors as the prior: 1 sigma = |value|; the factors 5-13 estimated
  function labScenario() {
    const lab = window.inslabLab;
    const raw = JSON.parse(JSON.stringify((lab && lab.lastScenario) || (lab && lab.meta && lab.meta.default_scenario) || {}));
    const prior = {}, estimate = [];
    const abs = (q) => String(q).trim().replace(/^[+\-−]\s*/, "");
    const nonzero = (q) => /[1-9]/.test(String(q).trim().split(/\s+/)[0].replace(/e[+\-]?\d+$/i, ""));
    const factors = (lab && lab.meta) ? lab.meta.factors : [];
    Object.entries(raw.errors || {}).forEach(([k, v]) => {
      const vals = Array.isArray(v) ? v : [v];
      if (!vals.some(nonzero)) return;
      prior[k] = Array.isArray(v) ? v.map(abs) : abs(v);
      const f = factors.find((x) => x.key === k);
      if (f && parseInt(f.number, 10) >= 5) estimate.push(k);
    });
    raw.aiding = { seed: 1, estimate, prior };
    return raw;
  }

  function body() {
    const src = $("#aid-source").value;
    const raw = src === "lab" ? labScenario() : JSON.parse(JSON.stringify(st.base));
    const aiding = Object.assign({}, raw.aiding || {});
    aiding.feedback = $('[data-aidkey="aiding.feedback"]').value;
    STREAMS.forEach((s) => {
      if (!$(`[data-aid-on="${s}"]`).checked) { delete aiding[s]; return; }
      const t = Object.assign({}, aiding[s] || {});
      $$(`[data-aidkey^="aiding.${s}."]`).forEach((el) => {
        const v = el.value.trim();
        const k = el.dataset.aidkey.split(".")[2];
        if (v === "") delete t[k]; else t[k] = withUnit(v, el.dataset.unit);
      });
      aiding[s] = t;
    });
    raw.aiding = aiding;
    return raw;
  }

  function showError(err) {
    const box = $("#aid-error");
    $$("[data-aidkey].invalid").forEach((el) => el.classList.remove("invalid"));
    if (!err) { box.hidden = true; box.textContent = ""; return; }
    box.hidden = false;
    box.textContent = err.message;
    if (err.key) {
      const el = $(`[data-aidkey="${CSS.escape(err.key)}"]`) || $(`[data-aid-on="${CSS.escape(err.key.split(".")[1] || "")}"]`);
      if (el) el.classList.add("invalid");
    }
  }

  function schedule() {
    st.changeAt = performance.now();
    clearTimeout(st.timer);
    st.timer = setTimeout(compute, DEBOUNCE_MS);
  }

  async function compute() {
    clearTimeout(st.timer);
    if (!st.base) return;
    if (st.inflight) st.inflight.abort();
    const ctrl = new AbortController();
    st.inflight = ctrl;
    const view = $("#view-aided");
    const raw = body();
    const id = ++st.id;
    view.dataset.state = "running";
    $("#aid-status").textContent = T.running;
    const t0 = performance.now();
    try {
      const res = await api("POST", "api/aided", raw, ctrl.signal);
      if (id !== st.id) return;
      const t1 = performance.now();
      st.last = res;
      st.lastBody = raw;
      showError(null);
      draw(res);
      const t2 = performance.now();
      st.times.push({ run: id, compute_ms: t1 - t0, draw_ms: t2 - t1,
        change_to_redraw_ms: st.changeAt === null ? null : t2 - st.changeAt });
      st.changeAt = null;
      $("#aid-status").textContent = fmt(T.aid_done, { ms: Math.round(t1 - t0), draw: Math.round(t2 - t1),
        updates: res.updates, rows: res.rows });
      view.dataset.runId = String(id);
      view.dataset.state = "done";
    } catch (err) {
      if (err.name === "AbortError" || id !== st.id) return;
      showError(err);
      $("#aid-status").textContent = "";
      view.dataset.runId = String(id);
      view.dataset.state = "error";
    } finally {
      if (st.inflight === ctrl) st.inflight = null;
    }
  }

  // -- plots -----------------------------------------------------------------------------------
  function line(x, y, name, meta, color, dash, extra) {
    return Object.assign({ x, y, name, meta, type: "scatter", mode: "lines",
      line: { color, dash: dash || "solid", width: dash ? 1.4 : 1.8 } }, extra || {});
  }

  function layout(title, xt, yt) {
    return { title: { text: title, font: { size: 14 } }, margin: { l: 60, r: 10, t: 36, b: 20 }, height: 340,
      xaxis: { title: { text: xt }, zeroline: false }, yaxis: { title: { text: yt } },
      legend: { orientation: "h", y: -0.3, yanchor: "top", font: { size: 10 } }, hovermode: "x unified" };
  }

  const label = (n) => (T.cols && T.cols[n]) || n;

  // the aided error of each column with its +-2 sigma band (a filled area), the free error dotted
  function banded(c, x, names) {
    const out = [];
    names.forEach((n, k) => {
      const two = c[`${n}.filter_two_sigma`];
      const hi = two.map((v) => (v === null ? null : v)), lo = two.map((v) => (v === null ? null : -v));
      out.push(line(x, hi, `${label(n)} ${T.aid_band}`, `${n}.plus_two_sigma`, BAND[k].replace("0.18", "0"), null,
        { legendgroup: `${n}.band`, showlegend: false, line: { width: 0 }, hoverinfo: "skip" }));
      out.push(line(x, lo, `${label(n)} ${T.aid_band}`, `${n}.minus_two_sigma`, BAND[k].replace("0.18", "0"), null,
        { legendgroup: `${n}.band`, fill: "tonexty", fillcolor: BAND[k], line: { width: 0 }, hoverinfo: "skip" }));
      out.push(line(x, c[`${n}.aided`], `${label(n)}, ${T.aid_aided}`, `${n}.aided`, PAL[k]));
      out.push(line(x, c[n], `${label(n)}, ${T.aid_free}`, `${n}.free`, PAL[k], "dot", { visible: "legendonly" }));
    });
    return out;
  }

  function limits(res, x, plot) {
    const out = [];
    res.spec.figures.filter((f) => f.plot === plot && !f.at_start).forEach((f) => {
      const title = LANG === "ru" ? f.title_ru : f.title_en;
      const common = { legendgroup: "802M", hovertemplate: `${title}: %{y:.4g} ${f.unit}<extra></extra>` };
      const name = `${T.limit}: ${title}`;
      if (f.quantity === "position" || f.quantity === "speed") {
        out.push(line(x, f.limit, name, `limit.${f.key}`, LIM, "dash", common));
      } else if (f.quantity === "tilt") {
        const band = (s) => f.limit.map((v) => (v === null ? null : s * v));
        out.push(line([...x, null, ...x], [...band(1), null, ...band(-1)], name, `limit.${f.key}`, LIM, "dot", common));
      }
    });
    return out;
  }

  function draw(res) {
    const c = res.columns;
    const hours = c.t_s.length && c.t_s[c.t_s.length - 1] > 7200;
    const k = hours ? 3600 : 60;
    const x = c.t_s.map((v) => v / k);
    const xt = hours ? T.time_h : T.time_min;
    const s = res.spec.series;
    const pos = (v) => v.map((y) => (y === null || y <= 0 ? null : y));  // log axis: the zeros at t = 0 left out
    const radial = [
      line(x, pos(s.free.radial_m), T.aid_free, "radial.free", GREY),
      line(x, pos(s.aided.radial_m), T.aid_aided, "radial.aided", PAL[0]),
      line(x, pos(s.filter.radial_m), T.aid_filter, "radial.filter", PAL[0], "dash"),
      ...limits(res, x, "position")];
    const lr = layout(T.aid_radial_title, xt, T.aid_radial_unit);
    lr.yaxis.type = "log";
    Plotly.react("plot-aid-radial", radial, lr, CONFIG);
    Plotly.react("plot-aid-position", banded(c, x, ["err_north_m", "err_east_m"]),
      layout(T.aid_pos_title, xt, T.pos_unit), CONFIG);
    Plotly.react("plot-aid-velocity", [...banded(c, x, ["err_vn_mps", "err_ve_mps"]), ...limits(res, x, "velocity")],
      layout(T.aid_vel_title, xt, T.vel_unit), CONFIG);
    Plotly.react("plot-aid-angles", [...banded(c, x, ["alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"]),
      ...limits(res, x, "angles")], layout(T.aid_ang_title, xt, T.ang_unit), CONFIG);
    tables(res);
    const w = $("#aid-warnings");
    w.hidden = !res.warnings.length;
    w.innerHTML = "";
    res.warnings.forEach((t) => { const p = document.createElement("p"); p.textContent = t; w.appendChild(p); });
  }

  function tables(res) {
    const spec = $("#aid-spec tbody");
    spec.innerHTML = "";
    res.spec.figures.forEach((f) => {
      const tr = document.createElement("tr");
      tr.dataset.figure = f.key;
      const cell = (v) => `<td data-value="${v === null ? "" : v}" class="${v === null ? "" : (v <= 1 ? "ok" : "bad")}">${g4(v)}</td>`;
      tr.innerHTML = `<td></td>${cell(f.ratio_free)}${cell(f.ratio_aided)}${cell(f.ratio_filter)}`;
      tr.firstChild.textContent = LANG === "ru" ? f.title_ru : f.title_en;
      spec.appendChild(tr);
    });
    const fin = $("#aid-final tbody");
    fin.innerHTML = "";
    Object.entries(res.final).forEach(([n, v]) => {
      const tr = document.createElement("tr");
      tr.dataset.column = n;
      tr.innerHTML = `<td></td><td data-value="${v.free}">${g4(v.free)}</td><td data-value="${v.aided}">${g4(v.aided)}</td><td data-value="${v.two_sigma}">${g4(v.two_sigma)}</td>`;
      tr.firstChild.textContent = label(n);
      fin.appendChild(tr);
    });
  }

  // -- wiring ----------------------------------------------------------------------------------
  function shown() { return !$("#view-aided").hidden; }

  async function init() {
    try {
      st.base = await api("GET", "api/aided/default");
      fill(st.base.aiding);
    } catch (err) {
      showError(err);
      return;
    }
    const view = $("#view-aided");
    view.addEventListener("input", (e) => { if (e.target.matches("input[data-aidkey]")) schedule(); });
    view.addEventListener("change", (e) => {
      const el = e.target;
      if (el.matches("select[data-aidkey], [data-aid-on]")) { st.changeAt = performance.now(); compute(); }
      if (el.matches('[data-aid-role="source"]')) {
        // the Lab tab's scenario keeps the tab's streams; ZUPT only measures while parked
        st.changeAt = performance.now();
        compute();
      }
    });
    view.addEventListener("click", (e) => {
      if (e.target.closest('[data-aid-action="run"]')) { st.changeAt = performance.now(); compute(); }
    });
    // the first computation when the tab is first shown; plots drawn hidden get its width then
    document.addEventListener("click", (e) => {
      const b = e.target.closest('[data-view="aided"]');
      if (!b) return;
      setTimeout(() => {
        if (!shown()) return;
        if (!st.last && !st.inflight) { st.changeAt = null; compute(); }
        $$("#view-aided .plot").forEach((d) => { if (d.data) Plotly.Plots.resize(d); });
      }, 0);
    });
    view.dataset.ready = "1";
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init); else init();
})();
