// "Check my answers" on the lab's task pages (docs/instructor.md): a student enters the class
// token once (kept in the tab's session storage, shared with the /class page), the form lists
// the quantities of the open task for that student's variant and sends them to
// POST api/class/variants/{student}/check; each answer is marked right, or wrong with the reason.
"use strict";
(function () {
  const { LANG, fmt } = window.INSLAB_PAGE;  // i18n.js: the page's language, strings, formats
  const T = {
    en: {heading: "Check my answers", intro: "Your variant's numbers for this task, checked against the answer key "
           + "with the class token your instructor gave you.", token: "class token", load: "Load my variant",
         check: "Check my answers", class_page: "the class page (your variant, the sheet, every task)",
         right: "right", wrong: "wrong", none: "This task has no checked numbers.",
         instructor: "This is the instructor's token: open the class page for the overview and any student's checks.",
         variant: "Variant {student}: factor {factor} = {value}, latitude {lat}°, speed {speed} m/s",
         result: "{right} of {total} right", empty: "Enter at least one answer.", need_token: "Enter your class token."},
    ru: {heading: "Проверить мои ответы", intro: "Числа вашего варианта по этому заданию, проверяемые по ключу "
           + "с токеном группы, выданным преподавателем.", token: "токен группы", load: "Загрузить мой вариант",
         check: "Проверить мои ответы", class_page: "страница группы (ваш вариант, лист задания, все задания)",
         right: "верно", wrong: "неверно", none: "В этом задании нет проверяемых чисел.",
         instructor: "Это токен преподавателя: откройте страницу группы, чтобы увидеть сводку и проверки студентов.",
         variant: "Вариант {student}: фактор {factor} = {value}, широта {lat}°, скорость {speed} м/с",
         result: "верно {right} из {total}", empty: "Введите хотя бы один ответ.", need_token: "Введите токен группы."},
  }[LANG];
  const KEY = "inslab_class_token";
  const mine = { variant: null };
  window.inslabClassCheck = mine;  // for the browser tests

  async function api(path, token, body) {
    const o = { method: body === undefined ? "GET" : "POST", headers: { "X-Class-Token": token },
      credentials: "same-origin" };
    if (body !== undefined) { o.headers["Content-Type"] = "application/json"; o.body = JSON.stringify(body); }
    const r = await fetch(path, o);
    const data = (r.headers.get("content-type") || "").includes("application/json") ? await r.json() : null;
    if (!r.ok) { const e = new Error((data && data.error) || `HTTP ${r.status}`); e.status = r.status; throw e; }
    return data;
  }

  function tasksOfGuide() {
    const g = window.inslabLab && window.inslabLab.guide;
    return g ? g.task : [];
  }

  function build(guide) {
    const box = document.createElement("section");
    box.className = "t-check";
    box.dataset.role = "class-check";
    box.innerHTML = `<h3></h3><p class="hint"><span class="cc-intro"></span> <a href="class" data-cc="class-link"></a></p>
      <div class="cc-login"><label><span class="cc-token-label"></span>
        <input type="password" data-cc="token" autocomplete="off" spellcheck="false" size="34"></label>
        <button type="button" data-cc="load"></button></div>
      <p class="cc-variant"></p>
      <table class="numbers cc-table" hidden><tbody></tbody></table>
      <button type="button" data-cc="check" hidden></button>
      <p class="cc-status" data-cc="status"></p>`;
    box.querySelector("h3").textContent = T.heading;
    box.querySelector(".cc-intro").textContent = T.intro;
    const link = box.querySelector('[data-cc="class-link"]');
    link.textContent = T.class_page;
    link.href = `class?lang=${LANG}`;
    box.querySelector(".cc-token-label").textContent = T.token + " ";
    box.querySelector('[data-cc="load"]').textContent = T.load;
    box.querySelector('[data-cc="check"]').textContent = T.check;
    box.querySelector('[data-cc="token"]').value = sessionStorage.getItem(KEY) || "";
    guide.appendChild(box);
    if (sessionStorage.getItem(KEY)) load(box);
  }

  function status(box, text, state) {
    const s = box.querySelector('[data-cc="status"]');
    s.textContent = text;
    s.dataset.state = state || "";
  }

  async function load(box) {
    const token = box.querySelector('[data-cc="token"]').value.trim();
    if (!token) { status(box, T.need_token, "error"); return; }
    try {
      const me = await api(`api/class/me?lang=${LANG}`, token);
      sessionStorage.setItem(KEY, token);
      if (me.role !== "student") { status(box, T.instructor, "error"); return; }
      const v = await api(`api/class/variants/${encodeURIComponent(me.student)}?lang=${LANG}`, token);
      mine.variant = v;
      box.querySelector(".cc-variant").textContent = fmt(T.variant, { student: v.student, factor: v.factor,
        value: v.factor_value, lat: v.latitude_deg, speed: v.speed_mps });
      const tasks = tasksOfGuide();
      if (tasks.includes(8)) {  // the azimuth error of tasks 8-9: the multiplier × 1° (docs/instructor.md)
        const psi = String(Math.abs(v.multiplier));
        box.querySelector(".cc-variant").textContent += `; ψ = ${LANG === "ru" ? psi.replace(".", ",") : psi}°`;
      }
      const qs = v.quantities.filter((q) => tasks.includes(q.task));
      const tb = box.querySelector(".cc-table tbody");
      tb.innerHTML = "";
      qs.forEach((q) => {
        const tr = document.createElement("tr");
        tr.dataset.quantity = q.key;
        tr.innerHTML = `<td class="cc-title"></td><td><input type="text" size="12" data-cc-q="${q.key}"></td>
          <td class="cc-unit"></td><td class="cc-verdict" data-cc-verdict="${q.key}"></td>`;
        tr.querySelector(".cc-title").textContent = q.title;
        tr.querySelector(".cc-unit").textContent = q.unit;
        tb.appendChild(tr);
      });
      box.querySelector(".cc-table").hidden = !qs.length;
      box.querySelector('[data-cc="check"]').hidden = !qs.length;
      status(box, qs.length ? "" : T.none, "");
      box.dataset.student = v.student;
    } catch (e) { status(box, e.message, "error"); }
  }

  async function check(box) {
    const token = box.querySelector('[data-cc="token"]').value.trim() || sessionStorage.getItem(KEY) || "";
    const answers = {};
    box.querySelectorAll("[data-cc-q]").forEach((el) => { if (el.value.trim()) answers[el.dataset.ccQ] = el.value.trim(); });
    if (!Object.keys(answers).length) { status(box, T.empty, "error"); return; }
    try {
      const r = await api(`api/class/variants/${encodeURIComponent(box.dataset.student)}/check`, token,
        { answers, lang: LANG });
      box.querySelectorAll("[data-cc-verdict]").forEach((td) => { td.textContent = ""; td.dataset.ok = ""; });
      r.verdicts.forEach((d) => {
        const td = box.querySelector(`[data-cc-verdict="${d.quantity}"]`);
        if (!td) return;
        td.dataset.ok = d.ok ? "1" : "0";
        td.textContent = d.ok ? `✓ ${T.right}` : `✗ ${T.wrong}: ${d.reason}`;
      });
      status(box, fmt(T.result, { right: r.right, total: r.total }), r.right === r.total ? "ok" : "wrong");
    } catch (e) { status(box, e.message, "error"); }
  }

  document.addEventListener("click", (e) => {
    const el = e.target.closest("[data-cc]");
    if (!el) return;
    const box = el.closest('[data-role="class-check"]');
    if (el.dataset.cc === "load") load(box);
    else if (el.dataset.cc === "check") check(box);
  });
  document.addEventListener("keydown", (e) => {
    if (e.key !== "Enter" || !e.target.closest) return;
    const box = e.target.closest('[data-role="class-check"]');
    if (!box) return;
    if (e.target.dataset.cc === "token") load(box);
    else if (e.target.dataset.ccQ) check(box);
  });

  // a task page is rebuilt each time one opens: add the form to it
  function watch() {
    document.querySelectorAll('[data-role="class-link"]').forEach((a) => { a.href = `class?lang=${LANG}`; });
    const g = document.getElementById("task-guide");
    if (!g) return;
    new MutationObserver(() => {
      if (!g.hidden && g.dataset.task && !g.querySelector('[data-role="class-check"]')) build(g);
    }).observe(g, { childList: true, attributes: true, attributeFilter: ["hidden", "data-task"] });
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", watch); else watch();
})();
