// Real inputs of the lab page (issue 24): a static sensor log -> POST api/allan (the Allan
// deviation with the fitted model, the terms, the [noise] snippet to copy); a track file (CSV,
// GPX, KML) -> POST api/track -> the scenario's motion.waypoints (motion.kind = "track"), then Run.
// lab.js calls window.inslabUpload.complete(raw) on every scenario it builds.
"use strict";

(function () {
  const { T, fmt, g4 } = window.INSLAB_PAGE;  // i18n.js: the page's strings and formats
  const $ = (sel) => document.querySelector(sel);
  const up = { track: null, allan: null };  // the loaded track (api/track's answer), the last fit
  window.inslabUpload = up;

  const post = (path, body) => window.inslabApi("POST", path, body);  // lab.js's JSON fetch

  function fail(box, err) { box.textContent = err.message; box.hidden = false; }

  // the scenario with the loaded track: its waypoints, and no [start] point (the track's own)
  up.complete = function (raw) {
    if (!raw.motion || raw.motion.kind !== "track") return raw;
    if (up.track) raw.motion.waypoints = up.track.waypoints;
    if (raw.start) ["latitude", "longitude", "track", "altitude"].forEach((k) => delete raw.start[k]);
    return raw;
  };

  async function analyse() {
    const box = $("#allan-error"), file = $("#allan-file").files[0];
    box.hidden = true;
    if (!file) { fail(box, new Error(T.up_no_file)); return; }
    document.body.dataset.allan = "running";
    $("#allan-status").textContent = T.up_running;
    try {
      const body = { csv: await file.text() };
      const units = $("#allan-units").value.trim();
      if (units) body.units = units;
      const res = await post("api/allan", body);
      up.allan = res;
      draw(res);
      document.body.dataset.allan = "done";
      $("#allan-status").textContent = fmt(T.up_allan_done, { n: res.samples, dt: res.sample_interval_s });
    } catch (err) {
      fail(box, err);
      document.body.dataset.allan = "error";
      $("#allan-status").textContent = "";
    }
  }

  function draw(res) {
    const traces = [];
    res.axes.forEach((ax) => {
      traces.push({ x: res.tau_s, y: ax.adev, name: ax.name, meta: `adev:${ax.name}`, type: "scatter", mode: "markers",
        error_y: { type: "data", symmetric: false, array: ax.hi95.map((h, i) => h - ax.adev[i]),
          arrayminus: ax.lo95.map((l, i) => ax.adev[i] - l) } });
      traces.push({ x: res.tau_s, y: ax.model, name: `${ax.name}: ${T.up_model}`, meta: `model:${ax.name}`,
        type: "scatter", mode: "lines" });
    });
    Plotly.react("plot-allan", traces, { title: T.up_allan_title, xaxis: { type: "log", title: "τ [s]" },
      yaxis: { type: "log", title: fmt(T.up_adev_axis, { unit: res.rate_unit }) }, margin: { t: 40 } },
    { responsive: true, displaylogo: false });
    const head = `<tr><th>${T.up_term}</th>${res.axes.map((a) => `<th>${a.name}</th>`).join("")}</tr>`;
    const rows = Object.keys(res.axes[0].terms).map((k) => {
      const unit = res.axes[0].terms[k].unit;
      return `<tr><td>${(T.up_terms[k] || k)} [${unit}]</td>` + res.axes.map((a) => {
        const t = a.terms[k];
        return `<td data-term="${k}:${a.name}">${g4(t.value)} (${g4(t.lo95)}–${g4(t.hi95)})</td>`;
      }).join("") + "</tr>";
    });
    const tab = $("#allan-table");
    tab.querySelector("thead").innerHTML = head;
    tab.querySelector("tbody").innerHTML = rows.join("");
    $("#allan-snippet").textContent = res.noise_toml;
    $("#allan-result").hidden = false;
  }

  async function loadTrack() {
    const box = $("#track-error"), file = $("#track-file").files[0];
    box.hidden = true;
    if (!file) { fail(box, new Error(T.up_no_file)); return; }
    const ext = (file.name.split(".").pop() || "").toLowerCase();
    const format = { csv: "csv", txt: "csv", gpx: "gpx", kml: "kml" }[ext];
    if (!format) { fail(box, new Error(fmt(T.up_bad_ext, { name: file.name }))); return; }
    document.body.dataset.track = "running";
    try {
      up.track = await post("api/track", { text: await file.text(), format });
      const kind = document.querySelector('[data-key="motion.kind"]');
      kind.value = JSON.stringify("track");
      const dur = document.querySelector('[data-key="run.duration"]');
      if (dur) dur.value = `${up.track.duration_s} s`;
      $("#track-status").textContent = fmt(T.up_track_done, { n: up.track.points, d: up.track.duration_s, name: file.name });
      document.body.dataset.track = "done";
      kind.dispatchEvent(new Event("change", { bubbles: true }));  // lab.js shows the kind and runs
    } catch (err) {
      fail(box, err);
      document.body.dataset.track = "error";
    }
  }

  function copySnippet() {
    const text = $("#allan-snippet").textContent;
    if (navigator.clipboard) navigator.clipboard.writeText(text).catch(() => {});
  }

  document.addEventListener("click", (e) => {
    const el = e.target.closest("[data-up]");
    if (!el) return;
    const a = el.dataset.up;
    if (a === "allan") analyse();
    else if (a === "track") loadTrack();
    else if (a === "copy") copySnippet();
    else if (a === "to-lab") { const b = document.querySelector('[data-view="lab"]'); if (b) b.click(); }
  });
})();
