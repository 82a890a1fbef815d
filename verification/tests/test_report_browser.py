"""The report on the coarse CI scenes, written by the real harness and opened in a real browser
(Debian's headless Chromium): every figure must load, and summary.json must carry the contract's
keys."""
import json
import re
import shutil
import subprocess

import pytest

from verification.analysis import tiers
from verification.page import report
from verification.runs import config
from verification.tests.conftest import ROOT

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--virtual-time-budget=15000", "--dump-dom"]


@pytest.fixture(scope="module")
def ci_report(ci_report_run):
    """The report folder of conftest's ci_report_run (the CI report from an empty cache)."""
    return ci_report_run[1]


def test_summary_has_the_contract_keys(ci_report):
    s = json.loads((ci_report / "summary.json").read_text())
    for scene in ("steel_plate_ci", "cfrp_plate_ci", "steel_plate_traction_ci"):
        entry = s["scenes"][scene]
        assert entry["reference"]["method"] == "fem"
        # The reference says how it was made: Richardson over three levels, or the finest run.
        assert entry["reference"]["kind"] in ("richardson", "finest run")
        assert len(entry["reference"]["extrapolation"]["spacings"]) == 3
        # the stored reference, current, and its uncertainty figures per receiver
        assert entry["reference"]["stale"] is False
        assert entry["reference"]["file"] == f"verification/references/{scene}.h5"
        for rec in ("A", "B", "C"):
            u = entry["reference_uncertainty"][rec]
            assert {"rel_l2", "rel_l2_crosscheck_band", "crosscheck_band_hz", "rel_l2_self",
                    "rel_l2_full_band_gap"} <= set(u)
            assert u["rel_l2"] == max(u["rel_l2_crosscheck_band"], u["rel_l2_self"])
        assert "rel_l2" in entry["reference_uncertainty"]["finest_efit_run"]["A"]
        # where the full-band gap lies: its frequency bands add up to it (Parseval)
        diag = entry["reference_diagnostics"]
        total = sum(b["difference"] ** 2 for b in diag["bands"]) ** 0.5
        assert total == pytest.approx(entry["reference_uncertainty"]["A"]["rel_l2_full_band_gap"], rel=1e-9)
        # the headline: every method with its errors, costs and one sentence
        head = entry["headline"]
        # (and the best MPS treatment beside the seed's, config.HEADLINE_VARIANTS, with its own times)
        assert set(head["methods"]) == {"mps", "efit", "fem", *config.HEADLINE_VARIANTS}
        for key, m in head["methods"].items():
            assert set(m["rel_l2"]) == {"A", "B", "C"} and m["finding"].endswith(".")
            assert set(m["time_to_error"]) == {"0.03", "0.01"}
            series = {c["series"] for c in m["time_to_error"].values() if c["series"]}
            assert all(report.headline_series(key)(x) for x in series), (key, series)
            # every run is linear at the scene's amplitude (the homogeneity check; kernel tier)
            h = m["homogeneity"]
            assert h["factor"] == 0.01 and h["passed"] and h["max"] < tiers.KERNEL, (scene, key, h)
            assert set(h["receivers"]) == {"A", "B", "C"}
        assert set(diag["methods"]) == {"fem", "efit"}
        # EFIT's analytic phase error at A for each of its three levels, finest last
        disp = [lv["spacing"] for lv in diag["efit_dispersion"]["levels"]]
        assert disp == [r["spacing"] for r in diag["methods"]["efit"]["levels"]] and disp == sorted(disp, reverse=True)
        assert set(entry["time_to_error"]) >= {"mps", "efit", "fem"}
        for m in ("mps", "efit", "fem"):
            run = entry["runs"][m]
            for k in ("spacing", "wall_time_s", "n_unknowns", "dt"):
                assert k in run, (scene, m, k)
            for rec in ("A", "B", "C"):
                assert {"rel_l2", "rel_l2_abs", "peak_rel", "shift_s"} <= set(run["errors"][rec])
    fronts = s["scenes"]["cfrp_plate_ci"]["wavefronts"]
    assert {"qP_x1_rel", "qP_x3_rel"} <= set(fronts["mps"])
    # the exact scenes (both steel loads) have the exact part and name it as the headline's second truth
    assert "exact" in s["scenes"]["steel_plate_ci"] and "exact" not in s["scenes"]["cfrp_plate_ci"]
    for scene, entry in s["scenes"].items():
        head = entry["headline"]
        assert head["truth"]["rel_l2"].startswith("the stored reference")
        exact_scene = scene in ("steel_plate_ci", "steel_plate_traction_ci")
        assert (head["truth"]["rel_l2_exact"] is not None) == exact_scene, scene
        for m in head["methods"].values():
            assert (set(m["rel_l2_exact"]) == {"A", "C"}) if exact_scene else m["rel_l2_exact"] is None, scene


@pytest.mark.parametrize("scene", ["steel_plate_traction_ci", "steel_plate_ci"])
def test_summary_has_the_exact_keys(ci_report, scene):
    """scenes.<exact scene>.exact (report.py's docstring), on the traction patch (Lamb) and the
    displacement patch (the punch): A and C compared in their windows, B left out and named, every
    method and the variants the report runs (drp, drp/face) with their errors, orders, speed against
    error, and the stored reference against the exact solution beside its uncertainty."""
    from verification.runs import config
    x = json.loads((ci_report / "summary.json").read_text())["scenes"][scene]["exact"]
    assert set(x["receivers"]) == {"A", "C"} and set(x["left_out"]) == {"B"}
    for w in x["receivers"].values():
        assert 0 < w["window_end_s"] <= min(w["valid_until_s"], 10e-6)
    assert set(x["runs"]) == {"mps", "efit", "fem"}
    for run in x["runs"].values():
        assert set(run["errors"]) == {"A", "C"}
        for e in run["errors"].values():
            assert {"rel_l2", "rel_l2_abs", "peak_rel", "shift_s", "window_end_s"} <= set(e)
    assert {"seed", "drp", "drp/face", "drp/face/axis"} <= set(x["mps_variants"])
    assert len(config.EXACT_SCENE_VARIANTS) == 3
    for series in ("fem", "efit:courant=1", "mps seed", "mps drp", "mps drp/face"):
        assert series in x["orders"], series
    # the stored levels give three spacings, hence an order, for the FEM and the EFIT cross-check
    assert len(x["orders"]["fem"]["spacings"]) >= 3 and x["orders"]["fem"]["A"] is not None
    assert x["orders"]["efit:courant=1"]["C"] is not None
    assert x["speed_vs_error"] and set(x["time_to_error"]) >= {"mps", "efit", "fem"}
    ref = x["reference"]
    assert ref["goal_A"] is None and ref["within_goal_A"] is None  # the goal is the full scene's
    for rec in ("A", "C"):
        r = ref["receivers"][rec]
        assert r["rel_l2"] > 0 and r["uncertainty"] > 0 and r["uncertainty_in_window"] > 0
        assert r["bounded"] == (r["rel_l2"] <= r["uncertainty"])
        assert r["crosscheck_rel_l2"] > 0 and r["finest_fem_run_rel_l2"] > 0
    assert len(ref["statements"]) == 2 and all("bound" in st for st in ref["statements"])


def test_every_figure_loads_in_chromium(ci_report):
    browser = shutil.which("chromium")
    if browser is None:
        pytest.fail("chromium is not installed (./suite test installs it)")
    index = ci_report / "index.html"
    pngs = sorted(p.name for p in ci_report.glob("*.png"))
    assert len(pngs) >= 6, pngs
    proc = subprocess.run([browser, *CHROMIUM_FLAGS, f"--user-data-dir={ci_report / 'chromium-profile'}",
                           index.as_uri()], capture_output=True, text=True, timeout=120)
    dom = proc.stdout
    m = re.search(r'data-images="(\d+)" data-images-loaded="(\d+)"', dom)
    assert m, f"the page's load handler did not run: {proc.stderr[-2000:]}"
    total, loaded = int(m.group(1)), int(m.group(2))
    assert total == len(pngs), (total, pngs)  # every PNG written is embedded once
    assert loaded == total
    # the page opens with its answer: a headline table per scene before the first scene's details
    heads = [m.start() for m in re.finditer(r'<table class="headline">', dom)]
    assert len(heads) == 3, dom[:2000]
    assert heads[-1] < dom.index("<h2>steel_plate_ci</h2>")
    # beside each answer table, the seed's Fig. 2 at A (the first screen)
    screens = re.findall(r'<div class="first-screen">(.*?)</div>\s*</div>', dom, flags=re.S)
    assert len(screens) == 3 and all('alt="' in x and "_fig2_A" in x for x in screens), screens[:1]


def test_the_answer_table_is_made_from_the_summary(ci_report, tmp_path):
    """`answer-table`: one row per scene and headline row, in the README between its markers."""
    from verification.page import answer_table
    s = json.loads((ci_report / "summary.json").read_text())
    text = answer_table.table(s)
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    expected = sum(len(e["headline"]["methods"]) for e in s["scenes"].values())
    assert len(rows) == expected == 3 * 5, text  # FEM, EFIT, the seed, drp/face, drp/face/axis
    fem = next(r for r in rows if r.startswith("| steel_plate_ci | FEM |"))
    assert f"{s['scenes']['steel_plate_ci']['headline']['methods']['fem']['rel_l2']['A']:.2%}" in fem
    readme = tmp_path / "README.md"
    readme.write_text(f"before\n{answer_table.BEGIN}\nold\n{answer_table.END}\nafter\n")
    from verification.cli import main
    assert main(["answer-table", str(ci_report / "summary.json"), "--readme", str(readme)]) == 0
    assert readme.read_text() == f"before\n{answer_table.BEGIN}\n{text}{answer_table.END}\nafter\n"
    readme.write_text("no markers\n")
    assert main(["answer-table", str(ci_report / "summary.json"), "--readme", str(readme)]) == 2
    assert readme.read_text() == "no markers\n"


def test_u1_on_the_symmetry_axis_is_zero_by_symmetry():
    """The traces figure says u1 = 0 at a receiver on the axis of a symmetric scene instead of
    plotting round-off (A and B of the seed plates; not C, not an off-centre patch)."""
    import tomllib
    t = tomllib.loads((ROOT / "scenes" / "steel_plate.toml").read_text())
    assert report.zero_by_symmetry(t) == {"A": {"u1"}, "B": {"u1"}}
    t["source"]["center"] = 0.04
    assert report.zero_by_symmetry(t) == {}
