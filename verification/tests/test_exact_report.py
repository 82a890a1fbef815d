"""The report's exact part (verification/page/report.py, scenes with an exact half-space solution) and its
windowed comparison (metrics.window_errors, exact.read_exact, exact.cached_exact).

Tiers (verification/analysis/tiers.py):
* KERNEL: the windowed comparison's identities: the exact histories against themselves give 0, a
  copy scaled by (1 + s) gives |s|, a copy changed only after the window gives 0 (on the real exact
  file of steel_plate_traction_ci and on hand-made traces); the observed order of an exact power law.
* harness units: bad input (a file that is not an exact file, a run without a receiver, a run or a
  window that does not cover the window) and the page's exact part rendered from hand-made data.
"""
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from verification.analysis import tiers
from verification.page import report
from verification.runs import config
from verification.truth import exact
from verification.analysis.metrics import ComparisonError, window_errors
from verification.analysis.results import RunResults, Trace
from verification.tests.conftest import ROOT

CI_SCENE = ROOT / config.EXACT_SCENES["steel_plate_traction_ci"]


def _run(receivers: dict[str, Trace], method="fem") -> RunResults:
    return RunResults(Path(f"/x/{method}.h5"), {"method": method}, receivers, None, None, [], None)


def _pulse(t, t0, width=0.4e-6):
    return np.exp(-((t - t0) / width) ** 2)


def _exact_like(end=12.5e-6, dt=1e-9):
    t = np.arange(int(round(end / dt)) + 1) * dt
    return _run({"A": Trace(t, 0.3 * _pulse(t, 5e-6), _pulse(t, 5e-6)),
                 "C": Trace(t, _pulse(t, 6e-6), -0.5 * _pulse(t, 6.5e-6))}, "exact")


def _copy(r: RunResults, scale=1.0, end=None, after=None) -> RunResults:
    """A run made from r's histories: scaled, on a longer axis to `end` (same step), with
    `after(t)` added beyond r's last sample."""
    out = {}
    for n, tr in r.receivers.items():
        dt = tr.t[1] - tr.t[0]
        t = tr.t if end is None else np.arange(int(round(end / dt)) + 1) * dt
        u1 = np.interp(t, tr.t, tr.u1, right=0.0) * scale
        u3 = np.interp(t, tr.t, tr.u3, right=0.0) * scale
        if after is not None:
            late = t > tr.t[-1]
            u1[late] += after(t[late])
            u3[late] -= after(t[late])
        out[n] = Trace(t, u1, u3)
    return _run(out, "run")


@pytest.fixture(scope="module")
def ci_exact(tmp_path_factory) -> exact.ExactFile:
    """The exact file of steel_plate_traction_ci (about 10 s), through the report's cache."""
    path = exact.cached_exact(CI_SCENE, tmp_path_factory.mktemp("results"))
    return exact.read_exact(path)


def _windows(ex):
    return {n: ex.window_end(n) for n in ex.run.receivers}


# --- kernel tier: identities of the windowed comparison -----------------------------------------

def test_exact_file_against_itself_is_zero(ci_exact):
    errors = window_errors(ci_exact.run, ci_exact.run, _windows(ci_exact))
    assert set(errors) == {"A", "C"}
    for e in errors.values():
        assert e["rel_l2"] == 0.0 and e["rel_l2_abs"] == 0.0 and e["peak_rel"] == 0.0
        assert abs(e["shift_s"]) <= tiers.KERNEL * e["window_end_s"]


@pytest.mark.parametrize("scale", [1.5, 0.98, 1.0 + 1e-4])
def test_scaled_copy_gives_the_known_number(ci_exact, scale):
    errors = window_errors(_copy(ci_exact.run, scale), ci_exact.run, _windows(ci_exact))
    for e in errors.values():
        assert e["rel_l2"] == pytest.approx(abs(scale - 1.0), rel=1e-9, abs=tiers.KERNEL)
        assert e["peak_rel"] == pytest.approx(scale - 1.0, rel=1e-9, abs=tiers.KERNEL)


def test_only_the_window_counts():
    """A run that equals the exact history in the window and is anything after it: 0; the same run
    compared over a window that reaches into the changed part is not."""
    ex = _exact_like()
    run = _copy(ex, end=20e-6, after=lambda t: 1e3 * np.sin(1e7 * t))
    e = window_errors(run, ex, {"A": 12.5e-6, "C": 12.5e-6})
    assert e["A"]["rel_l2"] <= tiers.KERNEL and e["C"]["rel_l2"] <= tiers.KERNEL
    assert e["A"]["window_end_s"] == 12.5e-6
    short = _copy(ex, scale=1.25, end=20e-6)
    e = window_errors(short, ex, {"A": 12.5e-6, "C": 7e-6})
    assert e["A"]["rel_l2"] == pytest.approx(0.25, rel=1e-9) and e["C"]["window_end_s"] == 7e-6


def test_a_copy_wrong_in_one_component_gives_its_share():
    """u1 doubled: the error is ||u1|| / ||(u1, u3)|| over the window."""
    ex = _exact_like()
    a = ex.receivers["A"]
    run = _run({**ex.receivers, "A": Trace(a.t, 2 * a.u1, a.u3)})
    e = window_errors(run, ex, {"A": 12.5e-6, "C": 12.5e-6})
    expected = math.sqrt(np.sum(a.u1 ** 2) / np.sum(a.u1 ** 2 + a.u3 ** 2))
    assert e["A"]["rel_l2"] == pytest.approx(expected, rel=tiers.KERNEL) and e["C"]["rel_l2"] == 0.0


def test_order_of_an_exact_power_law():
    rows = [{"series": "fem", "spacing": h, "wall_time_s": 1.0 / h,
             "errors": {"A": {"rel_l2": 3.0 * h ** 2}, "C": {"rel_l2": 0.5 * h ** 1.5}}} for h in (4e-4, 2e-4, 1e-4)]
    rows.append({"series": "efit", "spacing": 1e-4, "wall_time_s": 1.0, "errors": {"A": {"rel_l2": 0.1},
                                                                                   "C": {"rel_l2": 0.1}}})
    # the same spacing twice (a scene run and a level): counted once
    rows.append(dict(rows[0], wall_time_s=99.0))
    o = report.exact_orders(rows, ["A", "C"])
    assert o["fem"]["A"] == pytest.approx(2.0, abs=tiers.KERNEL) and o["fem"]["C"] == pytest.approx(1.5, abs=tiers.KERNEL)
    assert o["fem"]["spacings"] == [4e-4, 2e-4, 1e-4]
    assert o["efit"]["A"] is None and o["efit"]["spacings"] == [1e-4]


def test_the_row_at_a_spacing_does_not_depend_on_wall_times():  # kernel tier
    """A scene run and the mirror half's level at one spacing: the whole plate's errors enter the
    orders whichever ran faster (the fastest decided it before, and a loaded machine moved the
    report's orders by 1e-15)."""
    def row(mirror, wall, err):
        return {"series": "fem", "spacing": 5e-4, "mirror_x1": mirror, "wall_time_s": wall,
                "errors": {"A": {"rel_l2": err}}}
    for mirror_wall in (0.5, 2.0):
        o = report.exact_orders([row(False, 1.0, 0.0101), row(True, mirror_wall, 0.0102)], ["A"])
        assert o["fem"]["rel_l2"]["A"] == [0.0101]


# --- harness units: bad input, names, the page -------------------------------------------------

def test_read_exact_gives_windows_and_left_out(ci_exact):
    assert set(ci_exact.run.receivers) == {"A", "C"}
    assert set(ci_exact.left_out) == {"B"} and "bottom" in ci_exact.left_out["B"]
    end = config.end_time(str(CI_SCENE))
    for n in ("A", "C"):
        assert ci_exact.valid_until[n] > end  # the CI scene's 10 us end comes first
        assert end - ci_exact.run.attrs["dt"] < ci_exact.window_end(n) <= end


def test_cached_exact_is_reused(tmp_path, ci_exact):
    res = ci_exact.run.path.parents[1]
    again = exact.cached_exact(CI_SCENE, res)
    assert again == ci_exact.run.path and len(list((res / "exact").glob("*.h5"))) == 1


def test_read_exact_refuses_other_files(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(exact.ExactError, match="bad.h5"):
        exact.read_exact(bad)
    solver = tmp_path / "solver.h5"   # a results file, not an exact one
    with h5py.File(solver, "w") as f:
        from verification.analysis.results import REQUIRED_ATTRIBUTES
        for k in REQUIRED_ATTRIBUTES:
            f.attrs[k] = "fem" if k == "method" else 0
        g = f.create_group("receivers/A")
        for d in ("t", "u1", "u3"):
            g[d] = np.zeros(3)
    with pytest.raises(exact.ExactError, match="not an exact file"):
        exact.read_exact(solver)


def test_window_errors_bad_input():
    ex = _exact_like()
    with pytest.raises(ComparisonError, match="receiver C missing"):
        window_errors(_run({"A": ex.receivers["A"]}), ex, {"A": 12.5e-6, "C": 12.5e-6})
    with pytest.raises(ComparisonError, match="no window end"):
        window_errors(ex, ex, {"A": 12.5e-6})
    with pytest.raises(ComparisonError, match="not within the exact history"):
        window_errors(ex, ex, {"A": 13e-6, "C": 12.5e-6})
    short = _run({n: Trace(tr.t[tr.t <= 8e-6], tr.u1[tr.t <= 8e-6], tr.u3[tr.t <= 8e-6])
                  for n, tr in ex.receivers.items()})
    with pytest.raises(ComparisonError, match="not the window"):
        window_errors(short, ex, {"A": 12.5e-6, "C": 12.5e-6})


def test_series_names_of_the_exact_part():
    from verification.runs.runner import RunSpec
    s = "scenes/steel_plate_traction.toml"
    assert report.exact_series_name(RunSpec("mps", s)) == "mps seed"
    assert report.exact_series_name(RunSpec("mps", s, extra=("--variant", "drp", "--boundary", "face"))) == "mps drp/face"
    assert report.exact_series_name(RunSpec("fem", s, extra=("--mirror-x1",), ranks=2)) == "fem"
    assert report.exact_series_name(RunSpec("efit", s, courant=1.0, extra=("--mirror-x1",))) == "efit:courant=1"
    assert report.exact_series_name(RunSpec("mps", s, extra=("--re", "3.1"))) == "mps:re=3.1"
    # a flag among options with values: steel_plate's graded FEM levels
    assert report.series_name(RunSpec("fem", s, extra=("--mirror-x1", "--edge-layers", "2", "--edge-growth", "2"),
                                      ranks=2)) == "fem:mirror-x1,edge-layers=2,edge-growth=2"
    assert report.exact_series_name(RunSpec("fem", s, extra=("--mirror-x1", "--edge-layers", "2"))) == "fem:edge-layers=2"


def test_statement_says_plainly_whether_the_uncertainty_bounds_the_error():
    r = {"rel_l2": 2e-3, "uncertainty": 1e-3, "bounded": False, "uncertainty_in_window": 3e-3,
         "bounded_in_window": True}
    s = report.exact_statement("A", r)
    assert "does NOT bound" in s and s.count("bounds") == 1 and "2.00 of it" in s
    assert "no estimated uncertainty" in report.exact_statement("C", dict(r, uncertainty=None))


def test_exact_part_renders_from_hand_made_data():
    from verification.tests.test_report_template import PNG, page, section, text
    t = report._table(["a"], [[1.5]])
    x = {"file": "results/exact/s.h5", "goal_a": "0.05%",
         "windows": [{"receiver": "A", "valid_until_us": "12.498", "window_end_us": "12.498"}],
         "left_out": ["B: on the bottom face x3 = H (not a half-space point)"],
         "reference_table": t, "statements": ["At A the stored reference is 0.01% from the exact solution."],
         "runs_table": t, "orders_table": t, "figure": {"src": PNG, "alt": "conv"},
         "speed": {"figure": {"src": PNG, "alt": "speed"}, "table": t}}
    sec = dict(section(), exact=x)
    html = report.render_page(page(scenes=[{"headline": page()["scenes"][0]["headline"], "section": sec}]))
    s = text(html)
    for want in ("Against the exact solution (Lamb's problem)", "A to 12.498 µs (valid until 12.498 µs)",
                 "Left out: B: on the bottom face", "the issue's goal at A is 0.05%",
                 "At A the stored reference is 0.01% from the exact solution.", "Observed orders against the exact"):
        assert want in s, want
    del sec["exact"]["speed"]
    with pytest.raises(report.ReportValueMissing, match=r"section\.exact\.speed"):
        report.render_page(page(scenes=[{"headline": page()["scenes"][0]["headline"], "section": sec}]))
