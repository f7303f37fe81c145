// The class page of the inslab lab (docs/instructor.md): the instructor's overview, or a
// student's own variant with the answer checks of each task. Every request carries the class
// token in the X-Class-Token header.
"use strict";
(function () {
  const params = new URLSearchParams(location.search);
  const lang = params.get("lang") === "ru" ? "ru" : "en";
  const T = {
    en: {login: "Enter the class token you were given:", open: "Open", overview: "Class overview",
         csv: "Export CSV", show_key: "Answer key", generate: "Draw the class again", students: "students",
         seed: "seed", draw: "Draw", variant: "Variant", sheet: "Show the sheet", toml: "Download scenario.toml",
         check: "Check", right: "right", wrong: "wrong", student: "student", factor: "factor", value: "value",
         latitude: "latitude, °", figure: "figure", limit: "limit", checked: "checked", nright: "right",
         speed: "speed, m/s", motion: "motion", parked: "parked 24 h", moving: "zig-zag flight 4 h"},
    ru: {login: "Введите выданный вам токен группы:", open: "Открыть", overview: "Сводка по группе",
         csv: "Экспорт CSV", show_key: "Ключ ответов", generate: "Разыграть варианты заново", students: "студентов",
         seed: "зерно", draw: "Разыграть", variant: "Вариант", sheet: "Показать лист задания",
         toml: "Скачать scenario.toml", check: "Проверить", right: "верно", wrong: "неверно", student: "студент",
         factor: "фактор", value: "значение", latitude: "широта, °", figure: "показатель", limit: "допуск",
         checked: "проверено", nright: "верно", speed: "скорость, м/с", motion: "движение",
         parked: "стоянка 24 ч", moving: "полёт зигзагом 4 ч"},
  }[lang];
  document.documentElement.lang = lang;
  document.querySelectorAll("[data-t]").forEach((el) => { el.textContent = T[el.dataset.t] || el.dataset.t; });
  document.querySelectorAll("[data-lang]").forEach((a) => { a.href = "?lang=" + a.dataset.lang; });

  let token = params.get("class_token") || sessionStorage.getItem("inslab_class_token") || "";
  if (params.get("class_token")) {  // keep it out of the address bar and the history
    sessionStorage.setItem("inslab_class_token", token);
    params.delete("class_token");
    history.replaceState(null, "", location.pathname + (params.toString() ? "?" + params : ""));
  }
  const $ = (id) => document.getElementById(id);
  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}[c]));

  function showError(msg) { const e = $("cls-error"); e.textContent = msg; e.hidden = !msg; }

  async function api(path, opts) {
    const o = Object.assign({headers: {}}, opts || {});
    o.headers["X-Class-Token"] = token;
    if (o.body !== undefined) o.headers["Content-Type"] = "application/json";
    const r = await fetch(path, o);
    if (!r.ok) {
      let msg = r.status + "";
      try { msg = (await r.json()).error || msg; } catch (e) { /* not JSON */ }
      const err = new Error(msg); err.status = r.status; throw err;
    }
    return r;
  }

  async function start() {
    if (!token) { $("cls-login").hidden = false; return; }
    try {
      const me = await (await api("/api/class/me?lang=" + lang)).json();
      showError("");
      $("cls-login").hidden = true;
      if (me.role === "instructor") { await instructor(me); } else { await student(me.student, me.tasks); }
    } catch (e) {
      showError(e.message);
      if (e.status === 401) $("cls-login").hidden = false;
    }
  }

  // -- the instructor ------------------------------------------------------------------------
  async function instructor(me) {
    $("cls-instructor").hidden = false;
    const ov = await (await api("/api/class/variants")).json();
    $("cls-note").textContent = ov.note + " (seed " + ov.seed + ")";
    const qs = ov.rows.length ? Object.keys(ov.rows[0].results) : [];
    const keys = ["student", "factor", "value", "latitude", "speed", "figure", "limit", "checked", "nright"];
    const allq = new Set();
    ov.rows.forEach((r) => Object.keys(r.results).forEach((q) => allq.add(q)));
    const qcols = Array.from(allq);
    $("cls-overview").tHead.innerHTML = "<tr>" + keys.map((k) => "<th>" + esc(T[k]) + "</th>").join("") +
      qcols.map((q) => "<th>" + esc(q) + "</th>").join("") + "</tr>";
    $("cls-overview").tBodies[0].innerHTML = ov.rows.map((r) =>
      '<tr data-student="' + esc(r.student) + '"><td><a href="#" data-open="' + esc(r.student) + '">' + esc(r.student) +
      "</a></td><td>" + esc(r.factor) + "</td><td>" + esc(r.value) + "</td><td>" + r.latitude_deg + "</td><td>" +
      r.speed_mps + "</td><td>" + esc(r.figure) + "</td><td>" + esc(r.limit) + '</td><td data-col="checked">' +
      r.checked + '</td><td data-col="right">' + r.right + "</td>" +
      qcols.map((q) => (q in r.results ? '<td class="' + (r.results[q] ? "r" : "w") + '">' +
        (r.results[q] ? T.right : T.wrong) + "</td>" : "<td></td>")).join("") + "</tr>").join("");
    void qs;
    document.querySelectorAll("[data-open]").forEach((a) => a.addEventListener("click", (ev) => {
      ev.preventDefault(); student(a.dataset.open, me.tasks);
    }));
  }

  async function download(path, name) {
    const blob = await (await api(path)).blob();
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob); a.download = name; a.click();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  // -- a student's variant and the checks ------------------------------------------------------
  async function student(sid, tasks) {
    const v = await (await api("/api/class/variants/" + encodeURIComponent(sid) + "?lang=" + lang)).json();
    $("cls-student").hidden = false;
    $("cls-student").dataset.student = sid;
    $("cls-sid").textContent = sid;
    $("cls-variant").innerHTML = [
      [T.factor, v.factor + ". " + v.factor_title + " = " + v.factor_value],
      [T.latitude, v.latitude_deg], [T.motion, v.moving ? T.moving : T.parked], [T.speed, v.speed_mps],
      [T.figure, v.figure_title + " ≤ " + v.limit]].map((r) =>
      "<tr><th>" + esc(r[0]) + "</th><td>" + esc(r[1]) + "</td></tr>").join("");
    $("cls-student").scenario = v.scenario;
    $("cls-tasks").innerHTML = tasks.map((t) =>
      '<div class="cls-task" data-task="' + t.number + '"><h3>' + esc(t.title) + "</h3>" +
      v.quantities.filter((q) => q.task === t.number).map((q) =>
        '<p><label>' + esc(q.title) + " [" + esc(q.unit) + ']</label> <input data-answer="' + esc(q.key) +
        '" size="14"> <span data-verdict="' + esc(q.key) + '"></span></p>').join("") +
      '<button data-action="check" data-task="' + t.number + '">' + esc(T.check) + "</button></div>").join("");
    document.querySelectorAll('button[data-action="check"]').forEach((b) =>
      b.addEventListener("click", () => check(sid, b.closest(".cls-task"))));
  }

  async function check(sid, box) {
    const answers = {};
    box.querySelectorAll("[data-answer]").forEach((i) => { if (i.value.trim()) answers[i.dataset.answer] = i.value.trim(); });
    box.querySelectorAll("[data-verdict]").forEach((s) => { s.textContent = ""; s.className = ""; });
    try {
      const res = await (await api("/api/class/variants/" + encodeURIComponent(sid) + "/check",
        {method: "POST", body: JSON.stringify({answers: answers, lang: lang})})).json();
      showError("");
      res.verdicts.forEach((d) => {
        const s = box.querySelector('[data-verdict="' + d.quantity + '"]');
        s.className = d.ok ? "cls-ok" : "cls-wrong";
        s.dataset.ok = d.ok ? "1" : "0";
        s.textContent = d.ok ? T.right : T.wrong + ": " + d.reason;
      });
    } catch (e) { showError(e.message); }
  }

  document.addEventListener("click", async (ev) => {
    const b = ev.target.closest("button[data-action]");
    if (!b) return;
    const act = b.dataset.action;
    try {
      if (act === "login") {
        token = $("cls-token-input").value.trim();
        sessionStorage.setItem("inslab_class_token", token);
        await start();
      } else if (act === "csv") {
        await download("/api/class/overview.csv", "class-overview.csv");
      } else if (act === "key") {
        const k = await (await api("/api/class/key")).json();
        $("cls-key").textContent = JSON.stringify(k.key, null, 1); $("cls-key").hidden = false;
      } else if (act === "generate") {
        b.disabled = true;
        try {
          await api("/api/class/generate", {method: "POST", body: JSON.stringify(
            {students: parseInt($("cls-gen-students").value, 10), seed: parseInt($("cls-gen-seed").value, 10)})});
          await start();
        } finally { b.disabled = false; }
      } else if (act === "sheet") {
        const sid = $("cls-student").dataset.student;
        const html = await (await api("/api/class/variants/" + encodeURIComponent(sid) + "/sheet?lang=" + lang)).text();
        $("cls-sheet").srcdoc = html; $("cls-sheet").hidden = false;
      } else if (act === "toml") {
        const r = await fetch("/api/scenario/toml", {method: "POST", headers: {"Content-Type": "application/json"},
          body: JSON.stringify($("cls-student").scenario)});
        if (!r.ok) throw new Error((await r.json()).error);
        const a = document.createElement("a");
        a.href = URL.createObjectURL(await r.blob()); a.download = "scenario.toml"; a.click();
      }
    } catch (e) { showError(e.message); }
  });

  start();
})();
