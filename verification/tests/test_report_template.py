"""The report's page from its template (verification/page/templates/), rendered from small hand-made
data: no solver is run and nothing is drawn."""
import json
import re
from html.parser import HTMLParser

import pytest

from verification.page import report

PNG = "data:image/png;base64,iVBORw0KGgo="


def analysis(stale=False) -> dict:
    """A scene's summary entry, as far as the headline reads it (analyse_scene's keys)."""
    tte = {"0.03": {"wall_time_s": 1.5, "how": "interpolated", "series": "mps"},
           "0.01": {"wall_time_s": None, "how": "not reached by any run", "series": None}}
    return {"reference": {"stale": stale, "stale_reasons": ["fem numerics version 1, now 2"] if stale else []},
            "headline": {"methods": {"mps": {"spacing": 1e-4, "wall_time_s": 2.0, "n_unknowns": 1000, "dt": 1e-9,
                                             "rel_l2": {"A": 0.05, "B": 0.04, "C": 0.02},
                                             "time_to_error": tte,
                                             "finding": "MPS is <5 % off at A & so on."}},
                         "reference_uncertainty": {"A": 0.006, "B": 0.007}}}


def section(name="plate") -> dict:
    """A scene section's page data with every part present."""
    fig = {"src": PNG, "alt": f"{name}_x"}
    table = report._table(["a", "b"], [[1.23456, None], ["x<y", 7]])
    return {"name": name, "reference_missing": None,
            "reference_lines": [{"label": "Reference: FEM", "spacings_mm": "0.5, 0.25", "how": ", degree 2",
                                 "note": "Richardson"}],
            "stored": {"file": "verification/references/plate.h5", "date": "2026-01-01", "commit": "abc",
                       "host": "h", "numerics_versions": ["efit 1", "fem 2"], "stale": False},
            "uncertainty": {"phase_tolerance_rad": "0.5", "target": "0.5%", "table": table},
            "diagnostics": {"receiver": "A", "figure": fig, "bands": table, "direct_window_end_us": "1.00",
                            "limits": table, "efit_dispersion": {"distance_mm": "20", "table": table},
                            "efit_minus_fem": {"norm_finest": "1e-3", "norm_limits": "2e-3",
                                               "norm_direct_finest": "3e-3", "norm_direct_limits": "4e-3",
                                               "centroid_finest": "5 ps", "centroid_limits": "6 ps"}},
            "traces_figure": fig, "errors": table,
            "wavefronts": {"group_velocity_figure": fig, "snapshots_figure": fig, "differences_figure": None,
                           "table": table, "skipped": ["90° at 6 µs: outside the plate"], "threshold": "0.1",
                           "target": "0.5%", "reference_worst": 0.0024, "rays": "0°, 30°", "margin_periods": "1",
                           "errors_figure": fig},
            "speed": {"figure": fig, "max_extrapolation": "3", "table": table},
            "mps_variants": None, "exact": None,
            "mps_decomposition": {"parts": [{"label": "drp/face", "spacing_mm": "0.1", "courant": "0.5",
                                             "patch_edge": "spring", "notes": ["(d) edges: a note"], "table": table}]},
            "left_out": ["left out: results/cache/x.h5: KeyError: 'C'"],
            "run_settings": table}


def page(**kw) -> dict:
    p = {"notes": [], "scenes": [{"headline": report.headline_section("plate", analysis()), "section": section()}],
         "extra": {"fourier": None, "convergence": [], "bench": None, "stability": None},
         "generated": "2026-12-17T00:00:00+00:00", "wall_time_s": 12.4}
    p.update(kw)
    return p


class Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.chunks, self.skip = [], 0

    def handle_starttag(self, tag, attrs):
        self.skip += tag in ("script", "style")

    def handle_endtag(self, tag):
        self.skip -= tag in ("script", "style")

    def handle_data(self, data):
        if not self.skip:
            self.chunks.append(data)


def text(html: str) -> str:
    t = Text()
    t.feed(html)
    return " ".join(" ".join(t.chunks).split())


def test_headline_renders_from_a_hand_made_analysis():
    html = report.render_part("headline", report.headline_section("plate", analysis()))
    assert '<table class="headline">' in html and 'id="headline-plate"' in html
    assert "stale" not in html
    t = text(html)
    assert "rel-L2 A rel-L2 B rel-L2 C" in t and "5.00% 4.00% 2.00%" in t
    assert "1.5 s" in t  # time to 3 %: interpolated (its series is named in the findings)
    assert "missing: uncertainty at C" in t  # no uncertainty at C: said, not a blank cell
    assert "MPS is <5 % off at A & so on." in t
    assert "&lt;5 % off at A &amp; so on." in html  # autoescape
    stale = report.render_part("headline", report.headline_section("plate", analysis(stale=True)))
    assert "<b>stale</b>: fem numerics version 1, now 2." in stale
    assert "./suite reference build" in stale or "<code>" in stale


def test_page_renders_every_part():
    html = report.render_page(page(notes=["a note"]))
    assert html.startswith("<!doctype html>")
    assert html.count('<table class="headline">') == 1
    assert html.index('<table class="headline">') < html.index("<h2>plate</h2>")
    assert html.count("<img ") == 6 and html.count(f'src="{PNG}"') == 6
    t = text(html)
    for s in ("Verification report: MPS against EFIT and FEM", "a note", "The answer",
              "Reference: FEM (0.5, 0.25 mm, degree 2): Richardson",
              "Stored reference verification/references/plate.h5 , built 2026-01-01 at abc on h with numerics "
              "versions efit 1, fem 2 (current).", "Reference uncertainty", "target 0.5%",
              "Where the reference uncertainty lies (at A)", "EFIT minus FEM: ||u|| finest runs 1e-3",
              "Errors against the reference", "qP front reach against Christoffel",
              "target 0.5%, worst 0.24%", "90° at 6 µs: outside the plate", "Speed against error",
              "3x below", "Where the MPS error lives", "drp/face , l0 = 0.1 mm, courant 0.5, patch edges: spring",
              "(d) edges: a note", "left out: results/cache/x.h5: KeyError: 'C'", "Run settings",
              "1.23 – x<y 7", "Generated 2026-12-17T00:00:00+00:00 in 12 s."):
        assert s in t, s
    assert "data-images-loaded" in html  # the browser check's load handler


def test_page_extra_sections_and_the_one_prebuilt_fragment():
    from markupsafe import Markup
    table = report._table(["k"], [[1]])
    html = report.render_page(page(extra={
        "fourier": {"table": table, "missing": ["missing: the Fourier table of the MPS variant drp (x)"]},
        "convergence": [{"stem": "convergence_x", "figure": None, "table": table,
                         "orders": [{"series": "mps", "order": "2.00"}, {"series": "efit", "order": "needs two spacings"}]}],
        "bench": {"bandwidth_GBps": 10.5, "peak_gflops": None, "peak_assumption": "a<b", "table": table,
                  "missing": ["missing: fem: bench_fem not built"],
                  "whole_runs": report._table(["set-up share (2)"], [[0.0123]])},
        "stability": Markup("<p>stability <b>table</b></p>")}))
    t = text(html)
    assert "missing: the Fourier table of the MPS variant drp (x)" in t
    assert "Observed order at A: mps: 2.00, efit: needs two spacings" in t
    assert "Triad bandwidth 10.5 GB/s; peak assumed – GFLOP/s (a<b)." in t
    assert "missing: fem: bench_fem not built" in t
    assert "Whole runs of steel_plate to 5 µs" in t and "set-up share (2)" in t
    assert "<p>stability <b>table</b></p>" in html  # Markup: not escaped
    assert "(a&lt;b)" in html


def test_a_missing_value_fails_and_is_named():
    p = page()
    del p["scenes"][0]["section"]["speed"]
    with pytest.raises(report.ReportValueMissing, match=r"missing value: scenes\[0\]\.section\.speed"):
        report.render_page(p)
    h = report.headline_section("plate", analysis())
    del h["build_command"]
    h["stale"] = True
    with pytest.raises(report.ReportValueMissing, match=r"headline\.build_command .*parts\.html\.j2:\d+"):
        report.render_part("headline", h)
    p = page()
    del p["generated"]
    with pytest.raises(report.ReportValueMissing, match="'generated'"):
        report.render_page(p)


def test_a_scene_without_its_reference():
    msg = "plate: no stored reference (build it with ./suite reference build --scene plate)"
    p = page(scenes=[{"headline": {"name": "plate", "reference_missing": msg},
                      "section": {"name": "plate", "reference_missing": msg}}], notes=[msg])
    t = text(report.render_page(p))
    assert t.count(msg) == 3 and "<h2>plate</h2>" in report.render_page(p)


def test_left_out_runs_are_kept_for_the_page(capsys, tmp_path):
    class R:
        path = tmp_path / "x.h5"
    left = []
    report._left_out(R(), KeyError("C"), left)
    report._left_out(R(), KeyError("C"), left)
    assert left == [f"left out: {R.path}: KeyError: 'C'"]
    assert "[report] left out:" in capsys.readouterr().err


def test_bench_solver_missing_is_said(monkeypatch, tmp_path):
    monkeypatch.setenv("WAVE_RESULTS_DIR", str(tmp_path))
    monkeypatch.setenv("WAVE_BUILD_DIR", str(tmp_path / "no-build"))
    (tmp_path / "bench.json").write_text(json.dumps({
        "bandwidth_GBps": 9.0, "peak_gflops": 50.0, "peak_assumption": "2 cores",
        "solvers": {"efit": {"updates_per_s": 1e8}, "fem": {"missing": "bench_fem not built"}}}))
    summary = {}
    extra = report.extra_sections(tmp_path, summary)
    assert extra["fourier"] is None  # no mps_fourier and no table in results/: no section, as before
    assert extra["bench"]["missing"] == ["missing: fem: bench_fem not built"]
    assert [r[0] for r in extra["bench"]["table"]["rows"]] == ["efit"]
    assert re.search("missing: fem: bench_fem not built", text(report.render_page(page(extra=extra))))
