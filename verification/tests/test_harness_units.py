"""Units of the harness that need no solver: the benchmark normaliser, the cache key, the time to
an error (kernel tier: exact). The front check's units are in test_wavefronts.py."""
import numpy as np

from verification import bench
from verification.page import report
from verification.runs.runner import RunSpec, cache_key


def test_normalise_reads_each_solvers_counter_names():
    efit = {"name": "BM_efit_step/2/real_time", "updates_per_s": 3e8, "bytes_per_update": 56.0,
            "flops_per_update": 40.0, "triad_bytes_per_s": 2.0e10, "threads": 2.0}
    mps = {"name": "bm_step/list:0/threads:2", "particle_steps_per_s": 5e7,
           "bytes_per_particle_step": 120.0, "flops_per_particle_step": 600.0, "triad_GBps": 21.0}
    e, m = bench.normalise(efit), bench.normalise(mps)
    assert e["updates_per_s"] == 3e8 and e["bytes_per_update"] == 56.0 and e["threads"] == 2
    assert m["triad_bytes_per_s"] == 21.0e9 and m["threads"] == 2 and m["flops_per_update"] == 600.0
    assert bench.normalise({"name": "BM_triad", "bytes_per_second": 1.0}) is None
    # A benchmark that also reports its own bound must not have the bound read as its rate.
    with_bound = dict(efit, bound_updates_per_s=9e8, bound_bw_particle_steps_per_s=1e9)
    assert bench.normalise(dict(sorted(with_bound.items())))["updates_per_s"] == 3e8


def test_kernel_key_pairs_thread_counts_of_one_kernel():
    names = ["BM_efit_step/1/min_time:2.000/real_time", "BM_efit_step/2/min_time:2.000/real_time",
             "bm_step/list:0/threads:2/min_time:2.000/real_time",
             "BM_fem_step/p:4/threads:1/sparse:0/min_time:2.000/real_time"]
    assert [bench.kernel_key(n) for n in names] == ["BM_efit_step", "BM_efit_step", "bm_step/list:0",
                                                   "BM_fem_step/p:4/sparse:0"]
    # The contract's rows "efit", "mps", "fem" come from these names as the benchmarks spell them.
    real = {"efit": "BM_efit_block/steps:16/2/min_time:2.000/real_time",
            "mps": "bm_step/list:0/threads:2/variant:0/fused:1/composite:0/min_time:2.000/real_time",
            "fem": "BM_fem_step/p:4/threads:2/sparse:0/min_time:2.000/real_time"}
    assert {k: bench.kernel_key(v) for k, v in real.items()} == bench.HEADLINE


def test_cache_key_changes_with_every_setting():
    base = RunSpec("efit", "scenes/steel_plate_ci.toml")
    keys = {cache_key(s) for s in (base, RunSpec("efit", "scenes/steel_plate_ci.toml", spacing=1e-4),
                                   RunSpec("efit", "scenes/steel_plate_ci.toml", courant=0.4),
                                   RunSpec("efit", "scenes/steel_plate_ci.toml", extra=("--x", "1")),
                                   RunSpec("efit", "scenes/cfrp_plate_ci.toml"))}
    assert len(keys) == 5
    assert cache_key(base) == cache_key(RunSpec("efit", "scenes/steel_plate_ci.toml"))


def test_time_to_error_interpolates_and_limits_extrapolation():
    # Error halves and time quadruples per halving of the spacing: e = 0.08, 0.04, 0.02 at 1, 4, 16 s.
    pts = [{"method": "efit", "spacing": h, "rel_l2": e, "wall_time_s": w}
           for h, e, w in ((4e-4, 0.08, 1.0), (2e-4, 0.04, 4.0), (1e-4, 0.02, 16.0))]
    t = report.time_to_error(pts, targets=(0.03, 0.01, 0.003, 0.1))["efit"]
    # log-log between (0.04, 4 s) and (0.02, 16 s): w = 4 (0.04 / 0.03)^2.
    assert t["0.03"]["how"] == "interpolated" and np.isclose(t["0.03"]["wall_time_s"], 4 * (4 / 3) ** 2)
    assert t["0.01"]["how"].startswith("extrapolated") and np.isclose(t["0.01"]["wall_time_s"], 64.0)
    assert t["0.003"]["wall_time_s"] is None and t["0.003"]["how"] == "not reached"  # > 3x below
    assert t["0.1"]["how"].startswith("at most") and t["0.1"]["wall_time_s"] == 1.0


# Harness unit: the speed-against-error series keep one point per spacing, the fastest run.
def test_speed_points_keep_the_fastest_run_per_spacing():
    from verification.page import report
    pts = [{"method": "fem", "spacing": 0.0008333333333333334, "wall_time_s": 34.2, "rel_l2": 0.051},
           {"method": "fem", "spacing": 0.000833333333333, "wall_time_s": 3.5, "rel_l2": 0.051},
           {"method": "fem", "spacing": 0.0005, "wall_time_s": 17.9, "rel_l2": 0.024},
           {"method": "efit", "spacing": 0.0005, "wall_time_s": 99.0, "rel_l2": 0.3}]
    out = report.fastest_per_spacing(pts)
    assert sorted((p["method"], p["wall_time_s"]) for p in out) == [("efit", 99.0), ("fem", 3.5), ("fem", 17.9)]


def test_bench_goals_read_this_runs_figures():
    """The round-2 goals (issue #34) from one run's figures: the drp step against the fused passes of
    the same run, the fixed-traffic bounds, the whole-run scaling (unit: exact arithmetic)."""
    data = {"bandwidth_GBps": 48.0, "whole_runs": {"mps": {"scaling_1_to_2": 1.8}},
            "solvers": {"mps": {"updates_per_s": 1.0e8},
                        "mps:list:0/variant:2/fused:1/composite:0": {"updates_per_s": 2.0e8},
                        "mps:list:0/variant:2/fused:1/composite:1": {"updates_per_s": 3.0e8},
                        "fem": {"updates_per_s": 1.0e8, "vs_specfem2d_per_core": 1.5},
                        "efit": {"updates_per_s": 4.8e8}, "efit:BM_efit_step": {"updates_per_s": 4.0e8}}}
    g = {x["goal"].split(" ")[0] + " " + x["goal"].split(" ")[1]: x for x in bench.goals(data)}
    assert g["MPS drp"]["value"] == 1.5 and g["MPS drp"]["also"] == 3.0e8 / (48e9 / 96.0)
    assert g["FEM p4"]["value"] == 1.5 and g["FEM p4"]["also"] == 1.0e8 / (48e9 / 72.0)
    assert g["EFIT step"]["value"] == 4.8e8 / (48e9 / 80.0) and g["EFIT step"]["also"] == 4.8e8 / 4.0e8
    assert g["MPS whole"]["value"] == 1.8 and g["MPS seed"]["also"] == 1.0e8 / (48e9 / 88.0)
    # A run without the benchmarks (missing solvers) gives no figure, not an error.
    assert all(x["value"] is None for x in bench.goals({"solvers": {}}))
    assert g["MPS seed"]["value"] is None  # no kernel of its own in this round: no figure
