"""`inslab variants` and `inslab check`: the class folder, the exit codes 0/1/2 and the messages."""
from __future__ import annotations

import csv
import io
import json
import os
import re
import stat

import pytest

import inslab
from conftest import run_cli, write_file
from inslab.instructor import store


@pytest.fixture(scope="module")
def cls(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "klass"
    from inslab import cli

    code = cli.run_cli(["variants", "--students", "3", "--seed", "4", "--out", str(out), "--no-pdf"])
    assert code == 0
    return out


def test_variants_writes_a_class(cls):
    meta = json.loads((cls / "class.json").read_text(encoding="utf-8"))
    assert meta["seed"] == 4 and [v["student"] for v in meta["variants"]] == ["s01", "s02", "s03"]
    for sid in ("s01", "s02", "s03"):
        sc = inslab.load_scenario(cls / sid / "scenario.toml")  # loadable by the public loader
        assert sc.errors.nonzero()
        assert (cls / sid / "sheet_en.html").exists() and (cls / sid / "sheet_ru.html").exists()
    key = json.loads((cls / "key.json").read_text(encoding="utf-8"))
    assert set(key) == {"s01", "s02", "s03"} and "allowable_value" in key["s01"]
    assert stat.S_IMODE(os.stat(cls / store.SECRET_FILE).st_mode) == 0o600
    for name in (store.TOKENS_FILE, store.KEY_FILE, store.KEY_CSV):  # the instructor's files
        assert stat.S_IMODE(os.stat(cls / name).st_mode) == 0o600, name
    rows = list(csv.DictReader(io.StringIO((cls / store.KEY_CSV).read_text(encoding="utf-8"))))
    assert len(rows) == 3 * 13
    row = next(r for r in rows if r["student"] == "s02" and r["quantity"] == "schuler_period")
    assert float(row["value"]) == pytest.approx(key["s02"]["schuler_period"]["value"], rel=1e-5)
    assert row["unit"] == "min" and row["tolerance_percent"] == "1"


def test_variants_again_keeps_the_secret(cls, capsys):
    before = (cls / store.SECRET_FILE).read_text()
    code, out, err = run_cli(["variants", "--students", "3", "--seed", "4", "--out", str(cls), "--no-pdf"], capsys)
    assert code == 0, err
    assert (cls / store.SECRET_FILE).read_text() == before
    assert "all 3 variants are different" in out and store.token_for(before.strip(), "instructor") in out


def _answers(tmp_path, cls, sid, **over):
    k = json.loads((cls / "key.json").read_text(encoding="utf-8"))[sid]
    ans = {q: f'"{e["value"]:.6g} {e["unit"]}"' for q, e in k.items()}
    ans.update(over)
    body = f'variant = "{sid}"\n[answers]\n' + "".join(f"{q} = {v}\n" for q, v in ans.items())
    return write_file(tmp_path, body, "answers.toml"), k


def test_check_all_right_is_0_some_wrong_is_1(cls, tmp_path, capsys):
    p, _ = _answers(tmp_path, cls, "s02")
    code, out, err = run_cli(["check", str(p), "--class", str(cls)], capsys)
    assert code == 0, out + err
    assert "13 of 13 right" in out
    p, k = _answers(tmp_path, cls, "s02", foucault_period=f'{k_val(cls, "s02", "foucault_period") * 60:.6g}')
    code, out, err = run_cli(["check", str(p), "--class", str(cls), "--lang", "ru"], capsys)
    assert code == 1
    assert "минуты вместо часов" in out and "верно 12 из 13" in out
    rows = store.ClassFolder(cls).latest()["s02"]
    assert rows["foucault_period"][0] is False and rows["schuler_period"][0] is True


def k_val(cls, sid, q):
    return json.loads((cls / "key.json").read_text(encoding="utf-8"))[sid][q]["value"]


@pytest.mark.parametrize("setup, args, words", [
    (None, ["check", "{tmp}/none.toml", "--class", "{cls}"], "no such answers file"),
    ('variant = "s01"\n[answers]\nshuler = "1 min"\n', ["check", "{p}", "--class", "{cls}"], "unknown answer key 'shuler'"),
    ('[answers]\nerror_1h = "1 km"\n', ["check", "{p}", "--class", "{cls}"], "which variant?"),
    ('[answers]\nerror_1h = "1 km"\n', ["check", "{p}", "--class", "{cls}", "--variant", "s07"], "no such student"),
    ('[answers]\nerror_1h = "1 km"\n', ["check", "{p}", "--class", "{tmp}", "--variant", "s01"], "not a class folder"),
    ('[answers]\nerror_1h = "xyz"\n', ["check", "{p}", "--class", "{cls}", "--variant", "s01"],
     "answers.error_1h = 'xyz'"),
    ('[answers\n', ["check", "{p}", "--class", "{cls}", "--variant", "s01"], "invalid TOML"),
    (None, ["variants", "--students", "0", "--seed", "1", "--out", "{tmp}/o"], "--students 0"),
    (None, ["variants", "--students", "2", "--seed", "1", "--out", "{tmp}/o", "--lang", "de"], "--lang 'de'"),
    (None, ["variants", "--students", "2", "--seed", "1", "--out", "{tmp}/o", "--ranges", "{tmp}/r.toml"],
     "no such file"),
    ("[ranges]\nlatitudes = [100]\n", ["variants", "--students", "2", "--seed", "1", "--out", "{tmp}/o",
                                       "--ranges", "{p}"], "ranges.latitudes[0] = 100"),
])
def test_user_mistakes_are_exit_2_with_one_message(cls, tmp_path, capsys, setup, args, words):
    p = write_file(tmp_path, setup, "in.toml") if setup is not None else None
    argv = [a.format(tmp=tmp_path, cls=cls, p=p) for a in args]
    code, out, err = run_cli(argv, capsys)
    assert code == 2, out + err
    assert words in err and "Traceback" not in err and err.count("error:") == 1, err


def test_variants_with_ranges_and_a_pdf(tmp_path, capsys):
    """A ranges file that allows one variant for two students (said so); the PDF sheet."""
    r = write_file(tmp_path, '[ranges]\nfactors = ["7"]\nmultipliers = [2]\nlatitudes = ["60 deg"]\nspeeds = [200]\n'
                             'figures = ["speed_1h"]\nlimit_multipliers = [1]\nlanguages = ["ru"]\n', "r.toml")
    out_dir = tmp_path / "c"
    code, out, err = run_cli(["variants", "--students", "2", "--seed", "1", "--out", str(out_dir), "--ranges", str(r)],
                             capsys)
    assert code == 0, err
    assert "note: the ranges allow only 1 different variants for 2 students" in " ".join(out.split())
    pdf = (out_dir / "s01" / "sheet.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and len(pdf) > 5000
    assert len(re.findall(rb"/Type\s*/Page[^s]", pdf)) == 1  # one page
    ru = (out_dir / "s01" / "sheet_ru.html").read_text(encoding="utf-8")
    assert "200 мкg" in ru and "≤ <b>4 м/с</b>" in ru  # the factor and the limit, units in Russian
    assert "200 ug" in (out_dir / "s01" / "sheet_en.html").read_text(encoding="utf-8")


def test_lab_class_option_serves_that_folder(cls, monkeypatch, tmp_path, capsys):
    """`inslab lab --class DIR`: a folder that is no class is refused (exit 2, one message);
    a class folder is what the /class routes read."""
    from inslab import cli, lab

    seen = {}
    monkeypatch.setattr(lab, "serve", lambda *a, **k: seen.update(dir=os.environ.get("INSLAB_CLASS_DIR")))
    # `lab --class` sets INSLAB_CLASS_DIR in this process: setenv first so that monkeypatch
    # removes it again at teardown (a leaked class folder would put later lab servers behind
    # the class token)
    monkeypatch.setenv("INSLAB_CLASS_DIR", "")
    monkeypatch.delenv("INSLAB_CLASS_DIR")
    code, out, err = run_cli(["lab", "--class", str(tmp_path / "nope"), "--no-browser"], capsys)
    assert code == 2 and "--class" in err and "not a class folder" in err and "Traceback" not in err
    assert not seen
    code, out, err = run_cli(["lab", "--class", str(cls), "--no-browser"], capsys)
    assert code == 0, err
    assert seen["dir"] == str(cls.resolve())
    from fastapi.testclient import TestClient
    from inslab.lab.app import create_app

    with TestClient(create_app(warm=False), base_url="http://127.0.0.1") as client:
        tok = store.token_for(store.read_secret(cls), "s01")
        r = client.get("/api/class/me", headers={"X-Class-Token": tok})
        assert r.status_code == 200 and r.json()["student"] == "s01", r.text
