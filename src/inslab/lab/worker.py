"""The child process of a study or report job: ``python -m inslab.lab.worker FOLDER``.

Reads ``FOLDER/params.json`` (``kind`` "study" or "report", ``scenario`` in the TOML's
structure or null, ``study``, ``studies``, ``lang``, ``quick``), runs
:meth:`inslab.studies.Study.run` or :func:`inslab.report.build_report` into ``FOLDER`` and
writes ``FOLDER/result.json`` (conclusions, tables, and ``files``: download name -> path
relative to FOLDER). A problem the user can fix is written to ``FOLDER/error.txt`` (exit 2).
"""
from __future__ import annotations

import json
import sys
import traceback
from pathlib import Path


def _run(folder: Path) -> dict:
    from inslab.lab.service import load

    p = json.loads((folder / "params.json").read_text(encoding="utf-8"))
    scenario = load(p["scenario"]) if p.get("scenario") is not None else None
    lang, quick = p.get("lang", "en"), bool(p.get("quick", True))
    if p["kind"] == "study":
        from inslab.studies import STUDIES

        st = STUDIES[p["study"]]
        out = folder / p["study"]
        res = st.run(scenario, out, quick=quick, lang=lang)
        files = {f.name: str(Path(p["study"]) / f.name) for f in res.figures}
        files.update({f"{t}.csv": str(Path(p["study"]) / f"{t}.csv") for t in res.tables})
        ru = lang == "ru"
        return {"study": st.name, "task": list(st.task), "title": st.title_ru if ru else st.title_en,
                "conclusions": res.conclusions_ru if ru else res.conclusions_en,
                "methods": res.methods_ru if ru else res.methods_en,
                "figures": [{"name": f.name, "caption": res.captions.get(f.name, ("", ""))[1 if ru else 0]}
                            for f in res.figures],
                "tables": {t: {"title": res.table_titles.get(t, (t, t))[1 if ru else 0], "columns": cols}
                           for t, cols in res.tables.items()},
                "files": files}
    from inslab.report import build_report

    paths = build_report(scenario, folder, lang=lang, quick=quick, studies=p.get("studies"))
    files = {}
    for name in ("html", "pdf"):
        if paths.get(name) is not None and Path(paths[name]).exists():
            files[Path(paths[name]).name] = Path(paths[name]).name
    return {"lang": lang, "quick": quick, "studies": p.get("studies"), "files": files}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    folder = Path(argv[0])
    from inslab.lab.service import LabError

    try:
        doc = _run(folder)
    except LabError as exc:
        (folder / "error.txt").write_text(exc.message, encoding="utf-8")
        return 2
    except Exception as exc:  # a failure of the study itself: say so, keep the trace in the log
        traceback.print_exc()
        (folder / "error.txt").write_text(f"{type(exc).__name__}: {exc}", encoding="utf-8")
        return 1
    from inslab import io

    io.write_json(folder / "result.json", doc)  # atomic; NaN -> null
    return 0


if __name__ == "__main__":
    sys.exit(main())
