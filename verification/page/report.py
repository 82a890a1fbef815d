"""`./suite report`: the three solvers on the built-in scenes against the reference, written as
report/index.html (self-contained), report/summary.json and the figures as PNG files.

The page's layout is the Jinja2 template verification/page/templates/report.html.j2 (its parts are
macros in parts.html.j2); the functions here compute the values and hand it plain data.

On a scene with an exact half-space solution (config.EXACT_SCENES: steel_plate and
steel_plate_traction, and their CI variants in `--ci`) the report also runs the MPS variants of
config.EXACT_SCENE_VARIANTS at the scene's spacing, computes the exact histories once
(results/exact/, exact.cached_exact) and adds `scenes.<scene>.exact` to summary.json:

    exact.file                      the exact file (results layout, method "exact")
    exact.receivers.<R>             valid_until_s (the earliest reflected P arrival), window_end_s
                                    (min(time.end, valid_until) on the file's 1 ns samples): the
                                    comparison window [0, window_end_s] of each receiver compared
    exact.left_out.<R>              a receiver with no exact solution (B, on the bottom face) and why
    exact.runs.<method>             mps, efit, fem at the scene's resolution: spacing, wall_time_s,
                                    n_unknowns, errors.<R>.{rel_l2, rel_l2_abs, peak_rel, shift_s,
                                    window_end_s} (metrics.window_errors)
    exact.mps_variants.<variant>    [{spacing, wall_time_s, n_unknowns, errors}], coarsest first, for
                                    every MPS run in the cache, by mps_variant_label (seed, drp,
                                    drp/face, ...)
    exact.rows                      every current run (cache and stored levels): series (exact_series_name),
                                    speed_series (series_name), spacing, wall_time_s, n_unknowns,
                                    n_steps, threads, errors
    exact.orders.<series>           spacings, rel_l2.<R> (one per spacing), <R>: the observed order at R
                                    (None with one spacing)
    exact.speed_vs_error, exact.time_to_error   as the scene's own, with rel-L2 at A against the exact solution
    exact.reference                 goal_A (EXACT_GOAL_A; None on the CI scene), within_goal_A
                                    (None without a goal), statements (the plain
                                    sentences), receivers.<R>: rel_l2 (the stored reference vs exact),
                                    peak_rel, shift_s, window_end_s, uncertainty (the stored estimate,
                                    whole run), bounded, uncertainty_in_window (the same recipe over
                                    [0, window_end_s]), bounded_in_window, uncertainty_in_window_parts,
                                    crosscheck_rel_l2, finest_fem_run_rel_l2, finest_efit_run_rel_l2"""
from __future__ import annotations

import base64
import contextlib
import dataclasses
import datetime
import json
import math
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path

import jinja2
import numpy as np
from markupsafe import Markup

from verification.analysis import wavefronts
from verification.page import figures
from verification.runs import config, homogeneity
from verification.truth import exact, reference_build
from verification.analysis.christoffel import Material
from verification.analysis.metrics import (ComparisonError, compare, errors_against, observed_order, rel_l2_shift_removed,
                                  window_errors)
from verification.truth.reference_build import UNCERTAINTY_TARGET, ReferenceMissing, build_command
from verification.analysis.results import RunResults
from verification.runs.methods import registry, shown
from verification.runs.runner import (METHODS, ROOT, RunSpec, SolverFailed, cache_path, cached_runs, describe, read_cached,
                                 results_dir, run)
from verification.runs.runner import scene_spacing as runner_scene_spacing

SETTINGS_KEYS = ("method", "spacing", "dt", "stable_dt", "courant", "n_steps", "n_unknowns",
                 "threads", "wall_time_s", "setup_time_s", "degree", "re_over_l0", "n0", "rotation",
                 "version")


def wavefront_entries(table: dict, runs: dict[str, RunResults], stored, variant_runs: dict[str, RunResults],
                      notes: list[str] | None = None) -> dict | None:
    """contract §5 `wavefronts`: each run's qP reach errors along the front check's rays
    (verification/analysis/wavefronts.py), the stored reference's and its cross-check's first, then the three
    methods, then the cached MPS variant runs; None when the scene has no snapshots. A run whose
    snapshots are not on the scene's grid, or a scene whose source the check's model does not
    describe, goes to `notes` (the scene's `left_out`)."""
    ref = stored.reference
    if not ref.snapshots or not table.get("snapshots", {}).get("times"):
        return None
    try:
        geom = wavefronts.Geometry.from_scene(table)
    except ValueError as e:
        if notes is not None:
            notes.append(f"no front check: {e}")
        return None
    cases = wavefronts.plan(geom, table["snapshots"]["times"], ref.snapshot_x1, ref.snapshot_x3)
    wavefronts.resolution(geom, cases, ref.snapshot_x1, ref.snapshot_x3)
    candidates = {"reference": ref, "crosscheck": stored.crosscheck,
                  **{k: runs[k] for k in METHODS if k in runs}, **variant_runs}
    out = {}
    for key, r in candidates.items():
        if r is None or not r.snapshots:
            continue
        if not wavefronts.check_grid(r, ref.snapshot_x1, ref.snapshot_x3):
            if notes is not None:
                notes.append(f"left out of the front check: {key}: snapshots not on the scene's grid")
            continue
        out[key] = wavefronts.measure(r, geom, cases)
    return out


def front_overlay(table: dict, fronts: dict) -> dict:
    """What the snapshots figure draws of the front check: the predicted qP front from the patch at each
    snapshot time, the rays, the predicted front on each ray used and each run's measured front."""
    geom = wavefronts.Geometry.from_scene(table)
    times = table["snapshots"]["times"]
    rays = [(geom.point(float(th), 0.0), geom.point(float(th), geom.exit_distance(float(th))))
            for th in wavefronts.RAYS_DEG]
    predicted, measured = [], {}
    for key, entry in fronts.items():
        for ray in entry["rays"].values():
            for row in ray["rows"]:
                if key == "reference":
                    predicted.append((row["t"], *geom.point(ray["theta_deg"], row["predicted_m"])))
                if row["measured_m"] is not None:
                    measured.setdefault(key, []).append((row["t"], *geom.point(ray["theta_deg"], row["measured_m"])))
    return {"curves": {t: wavefronts.front_curve(geom, t) for t in times}, "rays": rays,
            "predicted": predicted, "measured": measured}


def wavefront_tables(fronts: dict) -> dict:
    """The front check's page data: the reach error of every run per ray and time used (the
    reference's first), the model's lead per case, and the cases left out with their reasons."""
    ref = fronts["reference"]
    cols = [(k, row["t"]) for k, ray in ref["rays"].items() for row in ray["rows"]]
    head = ["run"] + [f"{k}° {t * 1e6:g} µs" for k, t in cols] + ["mean 90° (qP_x1_rel)", "mean 0° (qP_x3_rel)"]

    def cell(entry, k, t):
        rows = [r for r in entry["rays"].get(k, {}).get("rows", []) if abs(r["t"] - t) < 1e-12]
        if not rows or rows[0]["rel"] is None:
            return None
        flag = "" if rows[0]["peak_resolved"] and not rows[0]["beyond_window"] else " *"
        return f"{rows[0]['rel']:+.2%}{flag}"

    pct = lambda x: None if x is None else f"{x:+.2%}"  # noqa: E731
    rows = [[key] + [cell(e, k, t) for k, t in cols] + [pct(e["qP_x1_rel"]), pct(e["qP_x3_rel"])]
            for key, e in fronts.items()]
    lead = {(k, row["t"]): row for k, ray in ref["rays"].items() for row in ray["rows"]}
    rows.append(["predicted front (mm)"] + [f"{lead[c]['predicted_m'] * 1e3:.2f}" for c in cols] + [None, None])
    rows.append(["correction: lead (ns)"] + [f"{lead[c]['lead_s'] * 1e9:.1f}" for c in cols] + [None, None])
    rows.append(["resolution (±)"] + [None if lead[c]["resolution_rel"] is None else f"{lead[c]['resolution_rel']:.2%}"
                                      for c in cols] + [None, None])
    skipped = [f"{k}° at {s['t'] * 1e6:g} µs: {s['reason']}"
               for k, ray in ref["rays"].items() for s in ray["skipped"]]
    return {"table": _table(head, rows), "skipped": skipped, "threshold": f"{ref['threshold']:g}",
            "target": f"{wavefronts.REFERENCE_REACH_TARGET:.1%}",
            "reference_worst": max((abs(r["rel"]) for ray in ref["rays"].values() for r in ray["rows"]
                                    if r["rel"] is not None), default=None)}


TARGETS = (0.03, 0.01, 0.003)
MAX_EXTRAPOLATION = 3.0  # extrapolate the time to an error at most this factor below the finest run's


def series_name(spec: RunSpec) -> str:
    """mps, efit, fem, or e.g. mps:variant=corrected for a run with solver options."""
    # "--key value" pairs as key=value, a flag alone (e.g. --mirror-x1) as its name
    parts, i, extra = [], 0, list(spec.extra)
    while i < len(extra):
        if i + 1 < len(extra) and not extra[i + 1].startswith("--"):
            parts.append(f"{extra[i].lstrip('-')}={extra[i + 1]}")
            i += 2
        else:
            parts.append(extra[i].lstrip("-"))
            i += 1
    if spec.courant is not None:
        parts.append(f"courant={spec.courant:g}")
    return spec.method + (":" + ",".join(parts) if parts else "")


def _left_out(r: RunResults, why: Exception, left_out: list[str] | None) -> None:
    """A cached run of the scene that cannot be compared with its reference (made from another
    text of the scene: other receivers, a shorter end) is left out, and said so: on stderr, and in
    `left_out` (the scene's summary entry and its section of the page)."""
    line = f"left out: {r.path}: {type(why).__name__}: {why}"
    print(f"[report] {line}", file=sys.stderr)
    if left_out is not None and line not in left_out:
        left_out.append(line)


def speed_error_points(scene_name: str, ref: RunResults, end: float,
                       extra: list[tuple[RunSpec, RunResults]] = (),
                       left_out: list[str] | None = None) -> list[dict]:
    """rel-L2 at A and wall time of every run of a scene whose numerics version is current (full
    length only): the cache's, and `extra` (the stored reference's level runs); a run that cannot
    be compared goes to `left_out`."""
    points = []
    for spec, r in [*cached_runs(scene_name), *extra]:
        if spec.end is not None:
            continue
        try:
            e = compare(r.receivers["A"], ref.receivers["A"], end)
        except (ComparisonError, KeyError) as err:
            _left_out(r, err, left_out)
            continue
        points.append({"method": series_name(spec), "rel_l2": e.rel_l2, "spacing": float(r.attrs["spacing"]),
                       "wall_time_s": float(r.attrs["wall_time_s"]), "n_steps": int(r.attrs["n_steps"]),
                       "n_unknowns": int(r.attrs["n_unknowns"]), "threads": r.attrs.get("threads"),
                       "label": f"{r.attrs['spacing'] * 1e3:.3g}mm"})
    return fastest_per_spacing(points)


def fastest_per_spacing(points: list[dict]) -> list[dict]:
    """One point per series and spacing: the fastest of the runs the cache holds for it (the same
    computation made twice, e.g. by a convergence study and the report's levels with the spacing
    spelled differently, or once on a loaded machine)."""
    best: dict = {}
    for p in points:
        key = (p["method"], float(f"{p['spacing']:.9g}"))
        if key not in best or p["wall_time_s"] < best[key]["wall_time_s"]:
            best[key] = p
    return list(best.values())


def time_to_error(points: list[dict], targets=TARGETS) -> dict:
    """Per series, the wall time at which rel-L2 at A reaches each target: log-log interpolation
    between the runs (ordered by spacing) that bracket it, or extrapolation from the two finest
    down to MAX_EXTRAPOLATION times below the finest run's error ("not reached" beyond)."""
    out = {}
    for series in sorted({p["method"] for p in points}):
        # A run with zero error is the reference itself (when it could not be extrapolated).
        pts = sorted((p for p in points if p["method"] == series and p["rel_l2"] > 0),
                     key=lambda p: -p["spacing"])
        rec = {}
        for target in targets:
            cell = {"wall_time_s": None, "how": "not reached" if pts else "no runs"}
            for a, b in zip(pts, pts[1:]):
                if (a["rel_l2"] - target) * (b["rel_l2"] - target) <= 0 and a["rel_l2"] != b["rel_l2"]:
                    f = np.log(target / a["rel_l2"]) / np.log(b["rel_l2"] / a["rel_l2"])
                    w = np.exp(np.log(a["wall_time_s"]) + f * np.log(b["wall_time_s"] / a["wall_time_s"]))
                    cell = {"wall_time_s": float(w), "how": "interpolated"}
                    break
            else:
                if pts and all(p["rel_l2"] <= target for p in pts):
                    cell = {"wall_time_s": pts[0]["wall_time_s"], "how": "at most (coarsest run is better)"}
                elif (len(pts) >= 2 and pts[-1]["rel_l2"] < pts[-2]["rel_l2"]
                      and target >= pts[-1]["rel_l2"] / MAX_EXTRAPOLATION):
                    a, b = pts[-2], pts[-1]
                    slope = np.log(b["wall_time_s"] / a["wall_time_s"]) / np.log(b["rel_l2"] / a["rel_l2"])
                    w = b["wall_time_s"] * (target / b["rel_l2"]) ** slope
                    cell = {"wall_time_s": float(w), "how": f"extrapolated from {b['rel_l2']:.2%}"}
            rec[f"{target:g}"] = cell
        out[series] = rec
    return out


def mps_variant_label(extra: tuple[str, ...]) -> str | None:
    """The variant a run's solver options name: "seed" for none, "drp" for `--variant drp`,
    "drp/face" with `--boundary face` (the face-aligned lattice), "drp/face/axis" with
    `--stabilisation axis` (drp's axis moduli); None for any other option."""
    opts = dict(zip(extra[::2], extra[1::2])) if len(extra) % 2 == 0 else None
    if opts is None or set(opts) - {"--variant", "--boundary", "--stabilisation"}:
        return None
    label = opts.get("--variant", "seed")
    if opts.get("--boundary", "cell") == "face":
        label += "/face"
    if opts.get("--stabilisation", "isotropic") == "axis":
        label += "/axis"
    return label


def mps_variant_entries(scene_name: str, ref: RunResults, end: float, left_out: list[str] | None = None) -> dict:
    """contract §5 `mps_variants`: every current full-length MPS run in the cache made with the
    scene's settings and at most `--variant NAME` and `--boundary B` (mps_variant_label), by variant
    and spacing, with its errors and its
    wall time per particle-step relative to the seed's at the same spacing."""
    by_variant: dict[str, dict[float, dict]] = {}
    for spec, r in cached_runs(scene_name):
        if spec.method != "mps" or spec.end is not None or spec.courant is not None:
            continue
        variant = mps_variant_label(spec.extra)
        if variant is None:
            continue
        try:
            errors = errors_against(r, ref, end)
        except (ComparisonError, KeyError) as err:
            _left_out(r, err, left_out)
            continue
        h = float(r.attrs["spacing"])
        steps = int(r.attrs["n_steps"]) * int(r.attrs["n_unknowns"])
        by_variant.setdefault(variant, {})[h] = {
            "spacing": h, "errors": errors, "wall_time_s": float(r.attrs["wall_time_s"]),
            "n_unknowns": int(r.attrs["n_unknowns"]), "n_steps": int(r.attrs["n_steps"]),
            "threads": r.attrs.get("threads"), "cost_per_step_s": float(r.attrs["wall_time_s"]) / steps}
    if set(by_variant) <= {"seed"}:
        return {}
    seed = by_variant.get("seed", {})
    out = {}
    for variant, rows in sorted(by_variant.items()):
        entries = []
        for h in sorted(rows, reverse=True):
            e = rows[h]
            e["cost_per_step_rel"] = e["cost_per_step_s"] / seed[h]["cost_per_step_s"] if h in seed else None
            entries.append(e)
        out[variant] = entries
    return out


def mps_variant_snapshot_runs(scene_name: str) -> dict[str, RunResults]:
    """The cached full-length MPS runs of a scene with snapshots, other than the scene run itself (the
    seed at the scene's spacing), by "mps:<variant> <l0> mm" (mps_variant_label): for the front check."""
    out = {}
    for spec, r in cached_runs(scene_name):
        if spec.method != "mps" or spec.end is not None or spec.courant is not None or not r.snapshots:
            continue
        variant = mps_variant_label(spec.extra)
        h = float(r.attrs["spacing"])
        if variant is None or (variant == "seed" and abs(h - runner_scene_spacing(spec.scene_path, "mps")) < 1e-12):
            continue
        out[f"mps:{variant} {h * 1e3:g} mm"] = r
    return dict(sorted(out.items()))


def variants_section(name: str, variants: dict, out_dir: Path) -> dict:
    """The MPS variants' table and convergence figure (page data)."""
    from verification.analysis.metrics import observed_order
    rows, plot_rows = [], []
    for variant, entries in variants.items():
        order = observed_order([e["spacing"] for e in entries], [e["errors"]["A"]["rel_l2"] for e in entries]) \
            if len(entries) >= 2 else None
        for e in entries:
            a = e["errors"]
            rows.append([variant, e["spacing"] * 1e3, a["A"]["rel_l2"], a["B"]["rel_l2"] if "B" in a else None,
                         a["C"]["rel_l2"] if "C" in a else None, a["A"]["peak_rel"], a["A"]["shift_s"] * 1e9,
                         e["wall_time_s"], e["cost_per_step_rel"], order])
            plot_rows.append({"series": variant, "spacing": e["spacing"], "rel_l2": a["A"]["rel_l2"], "order": order})
    first = plot_rows[0]["order"] if plot_rows else None
    p = figures.convergence_figure(plot_rows, first, out_dir / f"{name}_mps_variants.png",
                                   f"{name}: MPS variants, error at A against l0")
    return {"table": _table(["variant", "l0 (mm)", "rel-L2 A", "B", "C", "peak err A", "shift A (ns)", "wall (s)",
                             "cost/step vs seed", "order at A"], rows),
            "figure": _img(p)}


# --- the exact part (scenes with an exact half-space solution, config.EXACT_SCENES) --------------

# The issues' goals for the stored references of the steel plates: within 0.05 % (traction) and
# 0.1 % (the displacement patch, its uncertainty target) of the exact solution at A, and within
# their own estimated uncertainty at every receiver compared. The CI variants' coarse references
# have no such goal (their uncertainty says what they are).
EXACT_GOAL_A = {"steel_plate_traction": 5e-4, "steel_plate": 1e-3}
EXACT_MEASURES = ("rel_l2", "rel_l2_abs", "peak_rel", "shift_s", "window_end_s")


def exact_series_name(spec: RunSpec) -> str:
    """A run's series in the exact part: an MPS run by its variant label ("mps seed", "mps drp",
    "mps drp/face"), any other by series_name; the mirror half (--mirror-x1) counts as the whole
    plate, whose histories it gives to 1e-14 (README), so that a method's scene run and its
    reference levels make one convergence series."""
    extra = tuple(x for x in spec.extra if x != "--mirror-x1")
    if spec.method == "mps" and spec.courant is None and (label := mps_variant_label(extra)) is not None:
        return f"mps {label}"
    return series_name(dataclasses.replace(spec, extra=extra))


def _brief(errors: dict) -> dict:
    return {rec: {k: e[k] for k in EXACT_MEASURES} for rec, e in errors.items()}


def exact_rows(scene_name: str, ex: "exact.ExactFile", extra: list[tuple[RunSpec, RunResults]] = (),
               left_out: list[str] | None = None) -> list[dict]:
    """Every current full-length run of the scene (the cache's and `extra`, the stored reference's
    levels) against the exact solution in each receiver's window: one row per run and spacing (the
    fastest, as fastest_per_spacing: a level is both in the level cache and in the stored file)."""
    windows = {n: ex.window_end(n) for n in ex.run.receivers}
    best: dict = {}
    for spec, r in [*cached_runs(scene_name), *extra]:
        key = (series_name(spec), float(f"{float(r.attrs['spacing']):.9g}"))
        if spec.end is None and (key not in best or r.attrs["wall_time_s"] < best[key][1].attrs["wall_time_s"]):
            best[key] = (spec, r)
    rows = []
    for spec, r in best.values():
        try:
            errors = window_errors(r, ex.run, windows)
        except (ComparisonError, KeyError) as err:
            _left_out(r, err, left_out)
            continue
        rows.append({"series": exact_series_name(spec), "speed_series": series_name(spec),
                     "mirror_x1": "--mirror-x1" in spec.extra,
                     "spacing": float(r.attrs["spacing"]), "wall_time_s": float(r.attrs["wall_time_s"]),
                     "n_unknowns": int(r.attrs["n_unknowns"]), "n_steps": int(r.attrs["n_steps"]),
                     "threads": r.attrs.get("threads"), "errors": _brief(errors)})
    return rows


def exact_orders(rows: list[dict], receivers: list[str]) -> dict:
    """Per series: its spacings (one row each) and the observed order at each receiver (least-squares
    slope of log error on log spacing; None with one spacing). Of the rows at one spacing the whole
    plate's run is taken before the mirror half's (the same histories to 1e-14, not bit for bit),
    then the fastest: which errors enter never depends on wall times (it did: the report's orders
    moved by 1e-15 between two runs on a loaded machine, which the fault tests saw)."""
    def preferred(r: dict) -> tuple:
        return r.get("mirror_x1", False), r["wall_time_s"]
    out = {}
    for series in sorted({r["series"] for r in rows}):
        best: dict = {}
        for r in rows:
            key = float(f"{r['spacing']:.9g}")
            if r["series"] == series and (key not in best or preferred(r) < preferred(best[key])):
                best[key] = r
        pts = [best[h] for h in sorted(best, reverse=True)]
        entry = {"spacings": [p["spacing"] for p in pts],
                 "rel_l2": {rec: [p["errors"][rec]["rel_l2"] for p in pts] for rec in receivers}}
        for rec in receivers:
            entry[rec] = (observed_order(entry["spacings"], entry["rel_l2"][rec])
                          if len(pts) >= 2 and all(e > 0 for e in entry["rel_l2"][rec]) else None)
        out[series] = entry
    return out


def exact_reference_check(table: dict, stored, ex: "exact.ExactFile", goal_a: float | None = None) -> dict:
    """The stored numerical reference (and its cross-check, and the finest level of each) against
    the exact solution in each receiver's window, beside its estimated uncertainty: the stored one
    (over the whole run, [0, time.end]) and the same recipe (reference_build.uncertainty_figures)
    over the receiver's window only, the like-for-like figure. `bounded`: the true error is within
    the estimate."""
    windows = {n: ex.window_end(n) for n in ex.run.receivers}
    fem = [lv.run for lv in stored.levels.get("reference", [])]
    efit = [lv.run for lv in stored.levels.get("crosscheck", [])]
    ref_err = window_errors(stored.reference, ex.run, windows)
    cross_err = window_errors(stored.crosscheck, ex.run, windows) if stored.crosscheck is not None else {}
    def finest(runs: list[RunResults]) -> dict:
        return window_errors(min(runs, key=lambda r: float(r.attrs["spacing"])), ex.run, windows) if runs else {}
    fem_err, efit_err = finest(fem), finest(efit)
    stored_unc = stored.summary.get("uncertainty", {})
    fem_extrapolated = bool((stored.extrapolations.get("reference") or {}).get("extrapolated"))
    out = {"goal_A": goal_a, "receivers": {}}
    for rec, e in ref_err.items():
        u = stored_unc.get(rec, {}).get("rel_l2")
        in_window = None
        if stored.crosscheck is not None and len(fem) == 3 and len(efit) == 3:
            in_window = reference_build.uncertainty_figures(table, stored.reference, stored.crosscheck, fem, efit,
                                                            fem_extrapolated, windows[rec])[rec]
        uw = in_window["rel_l2"] if in_window else None
        out["receivers"][rec] = {
            "rel_l2": e["rel_l2"], "peak_rel": e["peak_rel"], "shift_s": e["shift_s"], "window_end_s": windows[rec],
            "uncertainty": u, "bounded": None if u is None else bool(e["rel_l2"] <= u),
            "uncertainty_in_window": uw, "bounded_in_window": None if uw is None else bool(e["rel_l2"] <= uw),
            "uncertainty_in_window_parts": None if in_window is None else {
                k: in_window[k] for k in ("rel_l2_crosscheck_band", "crosscheck_band_hz", "rel_l2_self",
                                          "rel_l2_self_finest", "rel_l2_self_last_difference")},
            "crosscheck_rel_l2": cross_err.get(rec, {}).get("rel_l2"),
            "finest_fem_run_rel_l2": fem_err.get(rec, {}).get("rel_l2"),
            "finest_efit_run_rel_l2": efit_err.get(rec, {}).get("rel_l2")}
    a = out["receivers"].get("A")
    out["within_goal_A"] = None if a is None or goal_a is None else bool(a["rel_l2"] <= goal_a)
    out["statements"] = [exact_statement(rec, r) for rec, r in out["receivers"].items()]
    if out["within_goal_A"] is not None:
        out["statements"].append(f"The issue's goal at A, {goal_a:.2%}: {'met' if out['within_goal_A'] else 'NOT met'} "
                                 f"({a['rel_l2']:.4%}).")
    return out


def exact_statement(rec: str, r: dict) -> str:
    """One plain sentence: does the reference's estimated uncertainty bound its true error at rec?"""
    def says(bounded):
        return "bounds" if bounded else "does NOT bound"
    text = f"At {rec} the stored reference is {r['rel_l2']:.4%} from the exact solution"
    if r["uncertainty"] is None:
        return text + "; it has no estimated uncertainty to compare with."
    text += (f"; its estimated uncertainty, {r['uncertainty']:.4%} over the whole run, {says(r['bounded'])} it "
             f"({r['rel_l2'] / r['uncertainty']:.2f} of it)")
    if r["uncertainty_in_window"] is not None:
        text += (f", and the same estimate over the exact window, {r['uncertainty_in_window']:.4%}, "
                 f"{says(r['bounded_in_window'])} it")
    return text + "."


def exact_summary(table: dict, stored, ex: "exact.ExactFile", runs: dict[str, RunResults],
                  levels: list[tuple[RunSpec, RunResults]], left_out: list[str] | None = None) -> dict:
    """summary.json `scenes.<scene>.exact` (documented in the module docstring)."""
    receivers = list(ex.run.receivers)
    windows = {n: ex.window_end(n) for n in receivers}
    rows = exact_rows(table["name"], ex, levels, left_out)
    out: dict = {
        "file": shown(ex.run.path),
        "receivers": {n: {"valid_until_s": ex.valid_until[n], "window_end_s": windows[n]} for n in receivers},
        "left_out": dict(ex.left_out)}
    out["runs"] = {m: {"spacing": float(runs[m].attrs["spacing"]), "wall_time_s": float(runs[m].attrs["wall_time_s"]),
                       "n_unknowns": int(runs[m].attrs["n_unknowns"]),
                       "errors": _brief(window_errors(runs[m], ex.run, windows))}
                   for m in METHODS if m in runs}
    variants: dict[str, list] = {}
    for r in sorted(rows, key=lambda r: -r["spacing"]):
        if r["series"].startswith("mps "):
            variants.setdefault(r["series"][4:], []).append(
                {k: r[k] for k in ("spacing", "wall_time_s", "n_unknowns", "errors")})
    out["mps_variants"] = variants
    out["rows"] = rows
    out["orders"] = exact_orders(rows, receivers)
    points = fastest_per_spacing([
        {"method": r["speed_series"], "rel_l2": r["errors"]["A"]["rel_l2"], "spacing": r["spacing"],
         "wall_time_s": r["wall_time_s"], "n_steps": r["n_steps"], "n_unknowns": r["n_unknowns"],
         "threads": r["threads"], "label": f"{r['spacing'] * 1e3:.3g}mm"} for r in rows if "A" in r["errors"]])
    out["speed_vs_error"] = points
    out["time_to_error"] = time_to_error(points)
    out["reference"] = exact_reference_check(table, stored, ex, EXACT_GOAL_A.get(table["name"]))
    return out


def exact_section(name: str, ex: dict, out_dir: Path) -> dict:
    """The exact part of a scene's section (page data) and its figures, from summary `exact`."""
    receivers = list(ex["receivers"])
    rc = ex["reference"]
    pct = lambda x: "–" if x is None else f"{x:.4%}"  # noqa: E731
    yes = lambda b: "–" if b is None else ("yes" if b else "NO")  # noqa: E731
    ref_rows = [[rec, pct(r["rel_l2"]), pct(r["uncertainty"]), yes(r["bounded"]), pct(r["uncertainty_in_window"]),
                 yes(r["bounded_in_window"]), pct(r["crosscheck_rel_l2"]), pct(r["finest_fem_run_rel_l2"]),
                 pct(r["finest_efit_run_rel_l2"])] for rec, r in rc["receivers"].items()]
    run_rows = sorted(ex["rows"], key=lambda r: (r["series"], -r["spacing"]))
    runs_table = _table(["series", "spacing (mm)"] + [f"rel-L2 {rec}" for rec in receivers]
                        + ["peak err A", "shift A (ns)", "wall (s)", "unknowns"],
                        [[r["series"], r["spacing"] * 1e3] + [r["errors"][rec]["rel_l2"] for rec in receivers]
                         + [r["errors"]["A"]["peak_rel"] if "A" in r["errors"] else None,
                            r["errors"]["A"]["shift_s"] * 1e9 if "A" in r["errors"] else None,
                            r["wall_time_s"], r["n_unknowns"]] for r in run_rows])
    orders = ex["orders"]
    orders_table = _table(["series", "spacings (mm)"] + [f"order at {rec}" for rec in receivers],
                          [[s, " / ".join(f"{h * 1e3:.4g}" for h in o["spacings"])]
                           + [o[rec] if o[rec] is not None else "needs two spacings" for rec in receivers]
                           for s, o in orders.items()])
    plot_rows = [{"series": s, "spacing": h, "rel_l2": e, "order": o.get("A")}
                 for s, o in orders.items() for h, e in zip(o["spacings"], o["rel_l2"].get("A", []))]
    figure = None
    if plot_rows:
        figure = _img(figures.convergence_figure(plot_rows, None, out_dir / f"{name}_exact_convergence.png",
                                                 f"{name}: error at A against the exact solution"))
    speed = None
    if ex["speed_vs_error"]:
        p = figures.speed_error_figure(ex["speed_vs_error"], out_dir / f"{name}_exact_speed_vs_error.png",
                                       f"{name}: wall time against error at A (exact solution)",
                                       xlabel="rel-L2 error at A against the exact solution, in A's window")
        speed = {"figure": _img(p),
                 "table": _table(["series"] + [f"{t:.1%}" for t in TARGETS],
                                 [[k] + [_tte_cell(v[f"{t:g}"]) for t in TARGETS]
                                  for k, v in ex["time_to_error"].items()])}
    return {"file": ex["file"],
            "windows": [{"receiver": rec, "valid_until_us": f"{w['valid_until_s'] * 1e6:.3f}",
                         "window_end_us": f"{w['window_end_s'] * 1e6:.3f}"} for rec, w in ex["receivers"].items()],
            "left_out": [f"{rec}: {why}" for rec, why in ex["left_out"].items()],
            "goal_a": None if rc["goal_A"] is None else f"{rc['goal_A']:.2%}",
            "reference_table": _table(["receiver", "reference vs exact", "estimated uncertainty (whole run)", "bounded",
                                       "same estimate, exact window", "bounded", "cross-check vs exact",
                                       "finest FEM level vs exact", "finest EFIT level vs exact"], ref_rows),
            "statements": rc["statements"], "runs_table": runs_table, "orders_table": orders_table,
            "figure": figure, "speed": speed}


def _tte_cell(c: dict) -> str:
    if c["wall_time_s"] is None:
        return "–"
    w = f"{c['wall_time_s']:.3g} s"
    return w if c["how"] == "interpolated" else f"{w} ({c['how']})"


def diagnostics_section(diag: dict, figure: dict) -> dict:
    """The band split and the scalar limits as two tables (page data; the template says one
    sentence on each), EFIT's analytic phase error and the EFIT-FEM gap when present."""
    rec = diag["receiver"]
    pairs = [(method, pair) for method, m in diag["methods"].items() for pair in m.get("level_bands", [])]
    rows = [[f"{b['f_lo_hz'] / 1e6:g}–{b['f_hi_hz'] / 1e6:g}" if b["f_hi_hz"] else f"> {b['f_lo_hz'] / 1e6:g}",
             f"{b['signal']:.3%}", f"{b['difference']:.3%}"]
            + [f"{pair['bands'][i]['difference']:.3%}" for _, pair in pairs] for i, b in enumerate(diag["bands"])]
    out = {"receiver": rec, "figure": figure,
           "bands": _table(["band (MHz)", "reference", "cross-check − reference"]
                           + [f"{m} {p['spacings'][0] * 1e3:g} − {p['spacings'][1] * 1e3:g} mm" for m, p in pairs],
                           rows)}
    head = ["method", "spacings (mm)", "||u||: order", "||u||: finest / limit − 1",
            "direct ||u||: order", "direct arrival centroid: order", "centroid: finest − limit (ns)"]
    rows = []
    for method, m in diag["methods"].items():
        lim = m["limits"]
        rel = lambda k: (lim[k]["finest"] / lim[k]["limit"] - 1) if lim[k]["limit"] else None  # noqa: E731
        cen = lim["centroid_direct_s"]
        rows.append([method, "/".join(f"{r['spacing'] * 1e3:g}" for r in m["levels"]), lim["norm"]["order"],
                     rel("norm"), lim["norm_direct"]["order"], cen["order"],
                     (cen["finest"] - cen["limit"]) * 1e9 if cen["limit"] else None])
    out["direct_window_end_us"] = f"{diag['direct_window_end_s'] * 1e6:.2f}"
    out["limits"] = _table(head, rows)
    out["efit_dispersion"] = None
    disp = diag.get("efit_dispersion")
    if disp:
        freqs = disp["frequencies_hz"]
        rows = [[f"{lv['spacing'] * 1e3:g}", f"{lv['dt'] * 1e9:.3g}", mode]
                + [("beyond the grid" if e is None else f"{e:.3g}") for e in lv["phase_error_rad"][mode]]
                for lv in disp["levels"] for mode in ("qP", "qS")]
        out["efit_dispersion"] = {
            "distance_mm": f"{disp['distance_m'] * 1e3:g}",
            "table": _table(["EFIT spacing (mm)", "dt (ns)", "mode"] + [f"{f / 1e6:g} MHz (rad)" for f in freqs], rows)}
    out["efit_minus_fem"] = None
    gap = diag.get("efit_minus_fem")
    if gap:
        def fmt(g, k, unit):
            v = g[k]
            return "not extrapolated" if v is None else (f"{v * 1e12:.1f} ps" if unit == "s" else f"{v:.2e}")
        out["efit_minus_fem"] = {
            "norm_finest": fmt(gap["norm"], "finest_rel", ""), "norm_limits": fmt(gap["norm"], "limits_rel", ""),
            "norm_direct_finest": fmt(gap["norm_direct"], "finest_rel", ""),
            "norm_direct_limits": fmt(gap["norm_direct"], "limits_rel", ""),
            "centroid_finest": fmt(gap["centroid_direct_s"], "finest_s", "s"),
            "centroid_limits": fmt(gap["centroid_direct_s"], "limits_s", "s")}
    return out


def run_settings(r: RunResults) -> dict:
    return {k: r.attrs[k] for k in SETTINGS_KEYS if k in r.attrs}


def _img(path: Path) -> dict:
    """A figure for the page: the PNG as a data URI (the page is self-contained)."""
    data = base64.b64encode(path.read_bytes()).decode()
    return {"src": f"data:image/png;base64,{data}", "alt": path.stem}


def _fmt(x, spec=".3g") -> str:
    """A table cell's text (the template's `cell` filter; the template escapes it)."""
    if x is None:
        return "–"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def _table(header: list[str], rows: list[list], css_class: str | None = None) -> dict:
    """A table for the page's `table` macro: header, rows of cells (values, formatted by `_fmt`)."""
    return {"header": list(header), "rows": [list(r) for r in rows], "css_class": css_class}


TEMPLATES = Path(__file__).resolve().parent / "templates"


class ReportValueMissing(LookupError):
    """The page's template asked for a value the report's Python side did not give it."""


class _Tracked(dict):
    """A dict of page data that knows where it sits in the page data (for the missing-value error)."""
    __slots__ = ("_path",)


def _tracked(value, path: str):
    """The page data with every dict a _Tracked naming its path, e.g. scenes[0].section.speed."""
    if isinstance(value, dict):
        t = _Tracked((k, _tracked(v, f"{path}.{k}" if path else str(k))) for k, v in value.items())
        t._path = path
        return t
    if isinstance(value, (list, tuple)):
        return [_tracked(v, f"{path}[{i}]") for i, v in enumerate(value)]
    return value


class _NamedUndefined(jinja2.StrictUndefined):
    """StrictUndefined whose message names the missing value's path in the page data."""
    __slots__ = ()

    @property
    def _undefined_message(self) -> str:
        if self._undefined_hint:
            return self._undefined_hint
        obj, name = self._undefined_obj, self._undefined_name
        if obj is jinja2.utils.missing:
            return f"missing value: {name!r} (not given to the template)"
        where = getattr(obj, "_path", None)
        if where is not None:
            return f"missing value: {where + '.' if where else ''}{name}"
        return f"missing value: {name!r} of {jinja2.utils.object_type_repr(obj)}"


def template_env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES),
                             autoescape=jinja2.select_autoescape(("html", "j2"), default_for_string=True,
                                                                 default=True),
                             undefined=_NamedUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    env.filters["cell"] = _fmt
    return env


def _render(call, what: str) -> str:
    try:
        return call()
    except jinja2.UndefinedError as e:
        lines = [f"{f.filename.rsplit('/', 1)[-1]}:{f.lineno}" for f in traceback.extract_tb(e.__traceback__)
                 if f.filename.endswith(".j2")]
        raise ReportValueMissing(f"{what}: {e.message}" + (f" (at {', '.join(lines)})" if lines else "")) from None


def render_page(page: dict) -> str:
    """report/index.html from the page data (see page_data); a value the template uses and `page`
    lacks raises ReportValueMissing naming it."""
    return _render(lambda: template_env().get_template("report.html.j2").render(_tracked(page, "")),
                   "report page")


def render_part(macro: str, data: dict) -> str:
    """One of the page's parts (parts.html.j2: headline, scene_section, table, figure) alone."""
    parts = template_env().get_template("parts.html.j2")
    return _render(lambda: str(getattr(parts.module, macro)(_tracked(data, macro))), f"report part {macro}")


# The pages' names of the built-in methods and of the headline MPS treatments (drp/face: the best on
# steel; drp/face/axis: the best on CFRP); any other registered method
# goes by its registry label (methods.toml).
_LABELS = {"mps": "MPS (the seed's formulation)", "efit": "EFIT", "fem": "FEM",
           "mps_drp_face": "MPS drp/face (drp's κ)",
           "mps_drp_face_axis": "MPS drp/face/axis (the material's axis moduli)"}


def method_label(key: str) -> str:
    if key in _LABELS:
        return _LABELS[key]
    return registry().methods[key].label if key in registry().methods else key


HEADLINE_TARGETS = (0.03, 0.01)


def collect_scene_runs(name: str, scene_file: str, notes: list[str], progress) -> dict[str, RunResults]:
    """The three methods at the scene's own resolutions (cached or computed)."""
    runs: dict[str, RunResults] = {}
    for key, spec in config.scene_runs(scene_file).items():
        try:
            runs[key] = progress(spec, f"{name}/{key}")
        except (SolverFailed, FileNotFoundError) as e:
            notes.append(f"{name}: {key} did not run: {e}")
    return runs


def variant_specs(name: str, scene_file: str) -> dict[str, RunSpec]:
    """The MPS variants the report runs itself, at the scene's spacing (label -> spec): the best
    treatment (config.HEADLINE_VARIANTS) on every scene, and on an exact scene
    config.EXACT_SCENE_VARIANTS too."""
    table = dict(config.HEADLINE_VARIANTS)
    if name in config.EXACT_SCENES:
        table |= config.EXACT_SCENE_VARIANTS
    return {label: RunSpec(method, scene_file, extra=extra) for label, (method, extra) in table.items()}


def collect_variant_runs(name: str, scene_file: str, notes: list[str], progress) -> dict[str, RunResults]:
    """The variant runs of variant_specs: they land in the cache, where the variants table and the
    exact part read every MPS run of the scene (other spacings and variants come from convergence
    studies); the headline's (config.HEADLINE_VARIANTS) are returned by label."""
    out = {}
    for label, spec in variant_specs(name, scene_file).items():
        try:
            r = progress(spec, f"{name}/{label}")
            if label in config.HEADLINE_VARIANTS:
                out[label] = r
        except (SolverFailed, FileNotFoundError) as e:
            notes.append(f"{name}: {label} did not run: {e}")
    # More points of the headline variants' time-to-error series (finer_specs), read from the
    # cache like a convergence study's.
    for label, spec in finer_specs(name, scene_file).items():
        try:
            progress(spec, f"{name}/{label}")
        except (SolverFailed, FileNotFoundError) as e:
            notes.append(f"{name}: {label} did not run: {e}")
    return out


def finer_specs(name: str, scene_file: str) -> dict[str, RunSpec]:
    """The headline variants at the scene's finer spacings (config.HEADLINE_FINER_SPACINGS), label ->
    spec: runs of the report without a homogeneity companion (the scene-spacing run has one)."""
    return {f"{label} at {h * 1e3:g} mm": RunSpec(method, scene_file, spacing=h, extra=extra)
            for label, (method, extra) in config.HEADLINE_VARIANTS.items()
            for h in config.HEADLINE_FINER_SPACINGS.get(name, {}).get(label, ())}


def report_specs(name: str, scene_file: str) -> dict[str, RunSpec]:
    """Every run the report makes on a scene: the three methods at the scene's resolutions and the
    MPS variants of variant_specs (label -> spec)."""
    return dict(config.scene_runs(scene_file)) | variant_specs(name, scene_file)


def collect_homogeneity(name: str, scene_file: str, notes: list[str], progress) -> dict[str, dict]:
    """Each report run's non-linearity at the scene's amplitude (verification/runs/homogeneity.py): the
    run against the same run at 1/100 of the amplitude, scaled (label -> homogeneity.residual)."""
    out = {}
    for label, spec in report_specs(name, scene_file).items():
        try:
            # the run itself is in the cache already (collect_scene_runs, collect_variant_runs)
            full = read_cached(spec) or progress(spec, f"{name}/{label}")
            h = homogeneity.check(spec, full=full, runner=lambda s, lb=label: progress(
                s, f"{name}/{lb} at {homogeneity.FACTOR:g} of the amplitude"))
            # which run it is, for the variants table (mps_variant_label: seed, drp, drp/face, ...)
            out[label] = h | {"spacing": float(full.attrs["spacing"]),
                              "variant": mps_variant_label(spec.extra) if spec.method == "mps" else None}
        except (SolverFailed, FileNotFoundError, homogeneity.HomogeneityError) as e:
            notes.append(f"{name}: {label}: no homogeneity check: {e}")
    return out


def collect_decomposition(name: str, scene_file: str, notes: list[str]) -> dict[str, dict]:
    """Where the headline MPS variant's error lives (verification/decompose.py) at the scene's
    spacing: its runs at a quarter of the courant number and with the other patch-edge treatment
    land in the cache (label -> decomposition)."""
    from verification.truth import decomposition
    out = {}
    for label, (method, extra) in config.HEADLINE_VARIANTS.items():
        if method != "mps":
            continue
        try:
            with computing():
                d = decomposition.decompose(scene_file, None, tuple(extra), quiet=True)
            d["runs"] = {k: shown(Path(v)) for k, v in d["runs"].items()}
            out[label] = d
        except (SolverFailed, FileNotFoundError, decomposition.DecomposeError) as e:
            notes.append(f"{name}: {label}: no error decomposition: {e}")
    return out


def decomposition_section(dec: dict) -> dict | None:
    """The page's "Where the MPS error lives" tables (one a headline variant) from summary
    `mps_decomposition`."""
    if not dec:
        return None
    from verification.truth import decomposition
    parts = [{"label": mps_variant_label(tuple(d["extra"])) or label, "spacing_mm": f"{d['spacing'] * 1e3:g}",
              "courant": f"{d['courant']:g}", "patch_edge": d["patch_edge"], "notes": d["notes"],
              "table": _table(decomposition.HEADER, decomposition.rows(d))} for label, d in dec.items()]
    return {"parts": parts}


# The wall seconds this process spent computing (or fetching from the cache) what the report
# analyses: solver runs, exact solutions, Fourier tables. The rest of its wall time is its own
# analysis and drawing (summary.json report_computing_time_s, report_analysis_time_s).
_computing = {"s": 0.0}


@contextlib.contextmanager
def computing():
    t = time.monotonic()
    try:
        yield
    finally:
        _computing["s"] += time.monotonic() - t


def exact_solution(name: str, scene_file: str, notes: list[str]) -> "exact.ExactFile | None":
    """The scene's exact histories (results/exact/, computed on first use: exact.cached_exact)."""
    from verification.runs.runner import results_dir
    try:
        with computing():
            path = exact.cached_exact(ROOT / scene_file, results_dir())
        return exact.read_exact(path)
    except exact.ExactError as e:
        notes.append(f"{name}: no exact solution: {e}")
        return None


def current_levels(stored, stale: list[str]) -> list[tuple[str, RunSpec, RunResults, dict]]:
    """(key, spec, run, provenance) of the stored reference's level runs, e.g. reference_2; none of
    a method whose numerics version is no longer current (stale_reasons names the method)."""
    stale_methods = {r.split()[0] for r in stale}
    return [(f"{kind}_{i}", lv.spec, lv.run, lv.provenance) for kind, levels in stored.levels.items()
            for i, lv in enumerate(levels) if lv.spec.method not in stale_methods]


def headline_series(key: str) -> "callable":
    """Which time-to-error series a headline row takes its times from: EFIT's and the FEM's every
    series (e.g. fem and fem:mirror-x1, the same operator); the seed's only its own ("mps", not a
    variant's); a headline variant (config.HEADLINE_VARIANTS) only its own."""
    if key in config.HEADLINE_VARIANTS:
        method, extra = config.HEADLINE_VARIANTS[key]
        own = series_name(RunSpec(method, "", extra=extra))
        return lambda series: series == own
    if key == "mps":
        return lambda series: series == "mps"
    return lambda series: series.split(":")[0] == key


def _time_to(tte: dict, method: str, target: float) -> dict:
    """The fastest of a headline row's series (headline_series) to reach `target` at A."""
    takes = headline_series(method)
    cells = [(series, c[f"{target:g}"]) for series, c in tte.items() if takes(series)]
    reached = [(series, c) for series, c in cells if c["wall_time_s"] is not None]
    if not reached:
        return {"wall_time_s": None, "how": "not reached by any run" if cells else "no runs", "series": None}
    series, c = min(reached, key=lambda sc: sc[1]["wall_time_s"])
    return c | {"series": series}


def finding(method: str, entry: dict, run_: RunResults, ref: RunResults, end: float, tte: dict) -> str:
    """One sentence on what the suite found for a method, from the numbers alone."""
    e = entry["errors"]["A"]
    removed = rel_l2_shift_removed(run_.receivers["A"], ref.receivers["A"], end, e["shift_s"])
    text = (f"{method_label(method)} at {entry['spacing'] * 1e3:.4g} mm is {e['rel_l2']:.1%} off at A in "
            f"{entry['wall_time_s']:.3g} s")
    if removed < 0.5 * e["rel_l2"]:
        text += (f", mostly an arrival-time shift of {e['shift_s'] * 1e9:+.1f} ns ({removed:.1%} with the shift "
                 "removed)")
    else:
        text += (f"; the waveform differs beyond a shift (peak {e['peak_rel']:+.1%}, shift "
                 f"{e['shift_s'] * 1e9:+.1f} ns, {removed:.1%} with the shift removed)")
    one = _time_to(tte, method, 0.01)
    if one["wall_time_s"] is None:
        text += "; no run of it reaches 1 % at A."
    else:
        text += f"; 1 % at A costs {one['wall_time_s']:.3g} s ({one['series']}, {one['how']})."
    return text


def analyse_scene(table: dict, end: float, runs: dict[str, RunResults], stored, stale: list[str],
                  exact_file: "exact.ExactFile | None" = None, linearity: dict[str, dict] | None = None,
                  variant_runs: dict[str, RunResults] | None = None) -> dict:
    """The scene's summary entry (contract §5) from its runs and its stored reference, with the exact
    part when `exact_file` is given: no solver is started and nothing is drawn."""
    ref, cross = stored.reference, stored.crosscheck
    s = stored.summary
    summary: dict = {"reference": {"method": ref.attrs.get("method", "fem"), "spacing": ref.attrs["spacing"], "degree": ref.attrs.get("degree"),
                                   "kind": s["reference"]["kind"], "extrapolation": stored.extrapolations["reference"],
                                   "stale": bool(stale), "stale_reasons": stale,
                                   "file": shown(stored.path),
                                   "numerics_versions": stored.numerics_versions, "built": stored.built}}
    entries = {}
    for key in METHODS:
        if key in runs:
            r = runs[key]
            entries[key] = {"spacing": r.attrs["spacing"], "wall_time_s": r.attrs["wall_time_s"],
                            "n_unknowns": r.attrs["n_unknowns"], "dt": r.attrs["dt"],
                            "errors": errors_against(r, ref, end),
                            "homogeneity": (linearity or {}).get(key)}
    summary["runs"] = entries
    # The headline's MPS variant rows (config.HEADLINE_VARIANTS), as the runs' entries.
    headline_entries = {k: e for k, e in entries.items() if k == "mps"}  # the best MPS next to the seed's
    for key, r in (variant_runs or {}).items():
        headline_entries[key] = {"spacing": r.attrs["spacing"], "wall_time_s": r.attrs["wall_time_s"],
                                 "n_unknowns": r.attrs["n_unknowns"], "dt": r.attrs["dt"],
                                 "errors": errors_against(r, ref, end), "homogeneity": (linearity or {}).get(key)}
    headline_entries |= {k: e for k, e in entries.items() if k != "mps"}
    # The report's other runs (the MPS variants of an exact scene) by label, e.g. mps_drp_face.
    summary["homogeneity"] = linearity or {}
    if (reference_method := ref.attrs.get("method", "fem")) in runs:
        summary["reference_self_convergence"] = errors_against(runs[reference_method], ref, end)
    if cross is not None and "uncertainty" in s:
        unc = {rec: dict(u) for rec, u in s["uncertainty"].items()}
        unc["crosscheck"] = {"method": cross.attrs.get("method", "efit"), "spacing": cross.attrs["spacing"],
                             "extrapolation": stored.extrapolations.get("crosscheck")}
        unc["finest_efit_run"] = s["finest_efit_run"]
        unc["finest_fem_run"] = s["finest_fem_run"]
        summary["reference_uncertainty"] = unc
        summary["reference_diagnostics"] = s["diagnostics"]
    levels = [(spec, r) for _, spec, r, _ in current_levels(stored, stale)]
    left_out: list[str] = []
    fronts = wavefront_entries(table, runs, stored, mps_variant_snapshot_runs(table["name"]), left_out)
    if fronts is not None:
        summary["wavefronts"] = fronts
    points = speed_error_points(table["name"], ref, end, extra=levels, left_out=left_out)
    summary["speed_vs_error"] = points
    summary["time_to_error"] = tte = time_to_error(points)
    variants = mps_variant_entries(table["name"], ref, end, left_out)
    if variants:
        _attach_homogeneity(variants, linearity or {})
        summary["mps_variants"] = variants
    if exact_file is not None:
        summary["exact"] = exact_summary(table, stored, exact_file, runs, levels, left_out)
    summary["left_out"] = left_out
    # Each headline row against the exact solution too, in each receiver's window (the truth the
    # answer table names beside the stored reference's number).
    exact_windows = {n: exact_file.window_end(n) for n in exact_file.run.receivers} if exact_file is not None else {}
    def against_exact(m: str) -> dict | None:
        if exact_file is None:
            return None
        r = runs[m] if m in runs else variant_runs[m]
        return {rec: x["rel_l2"] for rec, x in window_errors(r, exact_file.run, exact_windows).items()}
    summary["headline"] = {
        "truth": {"rel_l2": "the stored reference over [0, time.end]",
                  "rel_l2_exact": ("the exact half-space solution over each receiver's window [0, window_end_s]"
                                   if exact_file is not None else None)},
        "methods": {m: {"spacing": e["spacing"], "wall_time_s": e["wall_time_s"], "n_unknowns": e["n_unknowns"],
                        "dt": e["dt"], "rel_l2": {rec: x["rel_l2"] for rec, x in e["errors"].items()},
                        "rel_l2_exact": against_exact(m),
                        "homogeneity": e["homogeneity"],
                        "time_to_error": {f"{t:g}": _time_to(tte, m, t) for t in HEADLINE_TARGETS},
                        "finding": finding(m, e, runs[m] if m in runs else variant_runs[m], ref, end, tte)}
                    for m, e in headline_entries.items()},
        "reference_uncertainty": {rec: u["rel_l2"] for rec, u in s.get("uncertainty", {}).items()}}
    summary["run_files"] = {k: shown(r.path)
                            for k, r in runs.items()}
    return summary


def _attach_homogeneity(variants: dict, linearity: dict[str, dict]) -> None:
    """`homogeneity` on each variant entry the report checked (the same variant at the same
    spacing: collect_homogeneity records both), None on the others."""
    for variant, entries in variants.items():
        for e in entries:
            e["homogeneity"] = next((h for h in linearity.values() if h.get("variant") == variant
                                     and math.isclose(h["spacing"], e["spacing"], rel_tol=1e-12)), None)


def zero_by_symmetry(table: dict) -> dict[str, set[str]]:
    """The components that are zero by symmetry at each receiver: u1 on the axis x1 = W/2 of a
    scene symmetric about it (the patch centred; the orthotropic axes are the plate's, so the
    mirror x1 -> W - x1 maps the problem onto itself and u1 onto -u1)."""
    w, c = float(table["domain"]["width"]), float(table["source"]["center"])
    if abs(c - 0.5 * w) > 1e-12 * w:
        return {}
    return {r["name"]: {"u1"} for r in table.get("receivers", []) if abs(float(r["x1"]) - c) <= 1e-12 * w}


def headline_section(name: str, summary: dict, figure: dict | None = None) -> dict:
    """The scene's answer first (page data): method x (rel-L2 per receiver, wall time, unknowns,
    dt, time to 3 % and 1 % at A), the reference uncertainty, and one sentence per method."""
    h = summary["headline"]
    # every receiver that has a number: one without the reference's uncertainty or a method's error says so
    receivers = list(h["reference_uncertainty"])
    receivers += sorted({r for m in h["methods"].values() for r in m["rel_l2"]} - set(receivers))
    exact_recs = sorted({r for m in h["methods"].values() for r in (m.get("rel_l2_exact") or {})})
    rows = []
    for m, e in h["methods"].items():
        tte = [e["time_to_error"][f"{t:g}"] for t in HEADLINE_TARGETS]
        ex = e.get("rel_l2_exact") or {}
        rows.append([method_label(m)] + [f"{e['rel_l2'][r]:.2%}" if r in e["rel_l2"] else f"missing: rel-L2 at {r}"
                                          for r in receivers]
                    + [f"{ex[r]:.2%}" if r in ex else None for r in exact_recs]
                    + [e["wall_time_s"], e["n_unknowns"], e["dt"] * 1e9]
                    + [_tte_cell(c) for c in tte]
                    + [homogeneity.verdict(e.get("homogeneity"))])
    unc = h["reference_uncertainty"]
    rows.append([f"reference uncertainty (target {UNCERTAINTY_TARGET:.1%})"]
                + [f"{unc[r]:.2%}" if r in unc else f"missing: uncertainty at {r}" for r in receivers]
                + [None] * (6 + len(exact_recs)))
    ref = summary["reference"]
    return {"name": name, "reference_missing": None, "stale": ref["stale"], "stale_reasons": ref["stale_reasons"],
            "build_command": build_command(name),
            "table": _table(["method"] + [f"rel-L2 {r}" for r in receivers]
                            + [f"rel-L2 {r} vs exact (window)" for r in exact_recs]
                            + ["wall (s)", "unknowns", "dt (ns)"] + [f"time to {t:.0%} at A" for t in HEADLINE_TARGETS]
                            + ["non-linearity at this amplitude"],
                            rows, css_class="headline"),
            "findings": [e["finding"] for e in h["methods"].values()], "figure": figure}


def scene_section(name: str, table: dict, end: float, runs: dict[str, RunResults], stored, stale: list[str],
                  summary: dict, out_dir: Path) -> dict:
    """The scene's section of the page (page data) and its figures, from its summary (no solver is
    started)."""
    material = Material.from_scene(table)
    ref, cross = stored.reference, stored.crosscheck
    section: dict = {"name": name, "reference_missing": None}
    lines = []
    for kind, label in (("reference", "Reference: FEM"), ("crosscheck", "Cross-check: EFIT")):
        info = stored.summary.get(kind)
        if info:
            how = (f", degree {ref.attrs.get('degree')}" if kind == "reference" else
                   f", courant {stored.levels[kind][0].spec.courant:g}" if stored.levels[kind][0].spec.courant else "")
            lines.append({"label": label, "spacings_mm": ", ".join(f"{x * 1e3:.4g}" for x in info["spacings"]),
                          "how": how, "note": info["note"]})
    section["reference_lines"] = lines
    b = stored.built
    section["stored"] = {"file": summary["reference"]["file"], "date": b.get("date", "?"),
                         "commit": b.get("commit", "?"), "host": b.get("host", "?"),
                         "numerics_versions": [f"{m} {v}" for m, v in sorted(stored.numerics_versions.items())],
                         "stale": bool(stale)}
    section["uncertainty"] = None
    unc = summary.get("reference_uncertainty")
    if unc:
        recs = [r for r in unc if r not in ("crosscheck", "finest_efit_run", "finest_fem_run")]
        section["uncertainty"] = {
            "phase_tolerance_rad": f"{unc[recs[0]]['phase_tolerance_rad']:g}", "target": f"{unc[recs[0]]['target']:.1%}",
            "table": _table(
                ["receiver", "uncertainty", "(a) band gap", "band edge (MHz)", "(b) FEM self", "finest vs extrapolation",
                 "last level difference", "full-band gap", "finest EFIT run", "within target"],
                [[r, f"{u['rel_l2']:.3%}", f"{u['rel_l2_crosscheck_band']:.3%}", u["crosscheck_band_hz"] / 1e6,
                  f"{u['rel_l2_self']:.3%}", None if u["rel_l2_self_finest"] is None else f"{u['rel_l2_self_finest']:.3%}",
                  f"{u['rel_l2_self_last_difference']:.3%}", f"{u['rel_l2_full_band_gap']:.3%}",
                  f"{unc['finest_efit_run'][r]['rel_l2']:.3%}", "yes" if u["within_target"] else "NO"]
                 for r, u in ((r, unc[r]) for r in recs)])}
    section["diagnostics"] = None
    diag = summary.get("reference_diagnostics")
    if diag:
        p = figures.reference_diagnostics_figure(diag, out_dir / f"{name}_reference_diagnostics.png",
                                                 f"{name}: where the reference uncertainty lies")
        section["diagnostics"] = diagnostics_section(diag, _img(p))
    results = {k: runs[k] for k in METHODS if k in runs} | {"reference": ref}
    if cross is not None:
        results["crosscheck"] = cross
    p = figures.traces_figure(results, list(ref.receivers), out_dir / f"{name}_traces.png",
                              f"{name}: displacement at the receivers (first column: the seed's Fig. 2)",
                              zero_by_symmetry=zero_by_symmetry(table))
    section["traces_figure"] = _img(p)
    error_rows = [[key, rec, e["rel_l2"], e["rel_l2_abs"], e["peak_rel"], e["shift_s"] * 1e9, e["correlation"],
                   e["envelope_misfit"], e["phase_misfit"], entry["wall_time_s"], entry["n_unknowns"], entry["dt"] * 1e9]
                  for key, entry in summary["runs"].items() for rec, e in entry["errors"].items()]
    section["errors"] = _table(["method", "receiver", "rel-L2 (u)", "rel-L2 |u|", "peak err", "shift (ns)", "corr",
                                "env. misfit", "phase misfit", "wall (s)", "unknowns", "dt (ns)"],
                               error_rows) if error_rows else None
    section["wavefronts"] = None
    if "wavefronts" in summary:
        xs = table["source"]["center"]
        w = {"group_velocity_figure": _img(figures.group_velocity_figure(
            material, out_dir / f"{name}_group_velocity.png", f"{name}: group-velocity curves (seed Fig. 1(b))"))}
        snaps = {k: v for k, v in results.items() if v.snapshots and k in ("mps", "efit", "fem", "reference")}
        w["snapshots_figure"] = _img(figures.snapshots_figure(
            snaps, material, xs, out_dir / f"{name}_snapshots.png", f"{name}: |u| snapshots (seed Fig. 3)",
            fronts=front_overlay(table, summary["wavefronts"])))
        w["differences_figure"] = None
        if "reference" in snaps and len(snaps) > 1:
            w["differences_figure"] = _img(figures.difference_figure(snaps, "reference",
                                                                     out_dir / f"{name}_differences.png",
                                                                     f"{name}: difference maps"))
        w |= wavefront_tables(summary["wavefronts"])
        w["errors_figure"] = _img(figures.front_errors_figure(
            summary["wavefronts"], out_dir / f"{name}_front_errors.png",
            f"{name}: qP reach error along each ray (front check)", wavefronts.REFERENCE_REACH_TARGET))
        w["rays"] = ", ".join(f"{th:g}°" for th in wavefronts.RAYS_DEG)
        w["margin_periods"] = f"{wavefronts.MARGIN_PERIODS:g}"
        section["wavefronts"] = w
    section["speed"] = None
    points = summary["speed_vs_error"]
    if points:
        p = figures.speed_error_figure(points, out_dir / f"{name}_speed_vs_error.png",
                                       f"{name}: wall time against error at A")
        section["speed"] = {
            "figure": _img(p), "max_extrapolation": f"{MAX_EXTRAPOLATION:g}",
            "table": _table(["series"] + [f"{t:.1%}" for t in TARGETS],
                            [[k] + [_tte_cell(v[f"{t:g}"]) for t in TARGETS]
                             for k, v in summary["time_to_error"].items()])}
    section["mps_variants"] = (variants_section(name, summary["mps_variants"], out_dir)
                               if "mps_variants" in summary else None)
    section["exact"] = exact_section(name, summary["exact"], out_dir) if "exact" in summary else None
    section["mps_decomposition"] = decomposition_section(summary.get("mps_decomposition", {}))
    section["left_out"] = summary["left_out"]
    rows = [[k] + [run_settings(r).get(c) for c in SETTINGS_KEYS[1:]] + ["here"] for k, r in runs.items()]
    for kind, levels in stored.levels.items():
        for i, lv in enumerate(levels):
            p = lv.provenance
            rows.append([f"{kind}_{i}"] + [run_settings(lv.run).get(c) for c in SETTINGS_KEYS[1:]]
                        + [f"stored reference: {p.get('date', '?')}, {p.get('host', '?')}, {p.get('commit', '?')}"])
    section["run_settings"] = _table(["run"] + list(SETTINGS_KEYS[1:]) + ["computed"], rows)
    return section


def build_scene(name: str, scene_file: str, out_dir: Path, notes: list[str], progress,
                strict: bool = False, warnings: list[str] | None = None) -> tuple[dict, dict, dict]:
    """Collect, analyse and draw one scene: its summary entry, its headline and its section (page
    data for the template's `headline` and `scene_section`; render_part renders one alone).
    `notes` gets what kept a part of the report from being made (the report then exits 1),
    `warnings` what the reader must know about a part that was made (a stale reference)."""
    table = config.scene_table(scene_file)
    end = config.end_time(scene_file)
    try:
        stored, stale = reference_build.load(name, strict)
    except ReferenceMissing as e:
        notes.append(str(e))
        return {"reference": None, "reference_missing": str(e)}, {"name": name, "reference_missing": str(e)}, \
            {"name": name, "reference_missing": str(e)}
    if stale and warnings is not None:
        warnings.append(f"{name}: the stored reference is stale ({'; '.join(stale)}); it is used as it is "
                     f"(--strict refuses it); rebuild it with: {build_command(name)}")
    runs = collect_scene_runs(name, scene_file, notes, progress)
    exact_file = None
    variant_runs = collect_variant_runs(name, scene_file, notes, progress)
    if name in config.EXACT_SCENES:
        exact_file = exact_solution(name, scene_file, notes)
    linearity = collect_homogeneity(name, scene_file, notes, progress)
    decomposition = collect_decomposition(name, scene_file, notes)
    summary = analyse_scene(table, end, runs, stored, stale, exact_file, linearity, variant_runs)
    if decomposition:
        summary["mps_decomposition"] = decomposition
    # The first screen: the seed's Fig. 2 at A beside the answer table.
    overlay = {k: runs[k] for k in METHODS if k in runs} | dict(variant_runs) | {"reference": stored.reference}
    fig2 = _img(figures.fig2_figure(overlay, "A", out_dir / f"{name}_fig2_A.png",
                                    f"{name}: |u| at A (the seed's Fig. 2)"))
    return summary, headline_section(name, summary, fig2), scene_section(name, table, end, runs, stored, stale,
                                                                   summary, out_dir)

FOURIER_PPW = (6, 8, 10, 15, 20, 30)


def fourier_section(res: Path, summary: dict) -> dict | None:
    """The planar Fourier analysis of each MPS variant's interior operator on steel (mps_fourier,
    semi-discrete): worst phase-velocity error over directions at each particles-per-wavelength,
    and the interior stability limit. Written by build/bin/mps_fourier when not yet in results/;
    none when the tool is not built and results/ has none; a variant without its table is said
    missing on the page."""
    from verification.runs.runner import build_dir
    tool = build_dir() / "bin" / "mps_fourier"
    tables, missing = {}, []
    try:
        variants = describe("mps")["choices"]["mps.variant"]
    except FileNotFoundError:
        # No mps_solver built (nor the tool): the tables results/ already holds, if any.
        variants = sorted(f.name[len("mps_fourier_"):-len("_steel.json")] for f in res.glob("mps_fourier_*_steel.json"))
    for v in variants:
        path = res / f"mps_fourier_{v}_steel.json"
        why = f"{tool} is not built"
        if not path.exists() and tool.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            with computing():
                proc = subprocess.run([str(tool), "--variant", v, "--material", "steel", "-o", str(path)],
                                      capture_output=True, text=True)
            why = f"mps_fourier exit {proc.returncode}: {proc.stderr.strip()[-300:]}"
        if path.exists():
            tables[v] = json.loads(path.read_text())
        else:
            missing.append(f"missing: the Fourier table of the MPS variant {v} ({why})")
    if not tables and not tool.exists():
        return None
    rows, out = [], {}
    for v, d in tables.items():
        by_ppw = {r["ppw"]: r for r in d["rows"]}
        cells = []
        for n in FOURIER_PPW:
            r = by_ppw.get(n)
            cells += [r["worst_P"], r["worst_S"]] if r else [None, None]
        rows.append([v] + cells + [d.get("interior_limit_dt_cP_over_l0")])
        out[v] = {"worst_phase_error": {str(n): {"P": by_ppw[n]["worst_P"], "S": by_ppw[n]["worst_S"]}
                                        for n in FOURIER_PPW if n in by_ppw},
                  "interior_limit_dt_cP_over_l0": d.get("interior_limit_dt_cP_over_l0")}
    summary["mps_fourier_steel"] = out
    header = ["variant"] + [f"{b} {n} ppw" for n in FOURIER_PPW for b in ("P", "S")] + ["Δt c_P / l0 limit"]
    return {"table": _table(header, rows), "missing": missing}


def extra_sections(out_dir: Path, summary: dict) -> dict:
    """What other commands left in results/ (page data): the MPS variants' Fourier tables,
    convergence studies, benchmarks, the stability table."""
    from verification.runs.runner import results_dir
    res = results_dir()
    extra: dict = {"fourier": fourier_section(res, summary), "convergence": [], "bench": None, "stability": None}
    conv = sorted(res.glob("convergence_*.json"))
    if conv:
        summary["convergence"] = {}
        for c in conv:
            data = json.loads(c.read_text())
            summary["convergence"][c.stem] = {"observed_order_A": data["observed_order_A"],
                                              "rows": [{k: r[k] for k in ("series", "spacing", "rel_l2",
                                                                          "wall_time_s", "n_unknowns")}
                                                       for r in data["rows"]]}
            png = c.with_suffix(".png")
            figure = None
            if png.exists():
                target = out_dir / png.name
                target.write_bytes(png.read_bytes())
                figure = _img(target)
            extra["convergence"].append({
                "stem": c.stem, "figure": figure,
                "table": _table(["series", "spacing (mm)", "rel-L2 A", "peak err A", "shift A (ns)",
                                 "wall (s)", "unknowns"],
                                [[r["series"], r["spacing"] * 1e3, r["errors"]["A"]["rel_l2"],
                                  r["errors"]["A"]["peak_rel"], r["errors"]["A"]["shift_s"] * 1e9,
                                  r["wall_time_s"], r["n_unknowns"]] for r in data["rows"]]),
                # convergence.py's own words for a series with one spacing
                "orders": [{"series": k, "order": "needs two spacings" if v is None else f"{v:.2f}"}
                           for k, v in data["observed_order_A"].items()]})
    bench_file = res / "bench.json"
    if bench_file.exists():
        b = json.loads(bench_file.read_text())
        summary["bench"] = {k: v for k, v in b.items() if k != "raw"}
        extra["bench"] = {
            "bandwidth_GBps": b.get("bandwidth_GBps"), "peak_gflops": b.get("peak_gflops"),
            "peak_assumption": b.get("peak_assumption", "missing: the peak's assumption"),
            "table": _table(["solver", "updates/s", "bytes/update", "flops/update", "bound", "bound by",
                             "ratio", "1→2 threads"],
                            [[k, v.get("updates_per_s"), v.get("bytes_per_update"), v.get("flops_per_update"),
                              v.get("bound_updates_per_s"), v.get("bound_kind"), v.get("ratio"),
                              v.get("scaling_1_to_2")] for k, v in b["solvers"].items() if "missing" not in v]),
            "missing": [f"missing: {k}: {v['missing']}" for k, v in b["solvers"].items() if "missing" in v],
            # Whole runs of steel_plate (bench.py: WHOLE_RUN_END): the set-up's share and the run's own
            # scaling beside the kernels'.
            "whole_runs": _table(["solver", "parallel", "wall 1 (s)", "wall 2 (s)", "set-up share (2)",
                                  "time loop 1→2", "whole run 1→2"],
                                 [[k, v.get("parallel"), v.get("1", {}).get("wall_time_s"),
                                   v.get("2", {}).get("wall_time_s"), v.get("2", {}).get("setup_share"),
                                   v.get("scaling_1_to_2"), v.get("wall_scaling_1_to_2")]
                                  for k, v in b.get("whole_runs", {}).items()]) if b.get("whole_runs") else None}
    stab = out_dir / "stability.html"
    if stab.exists():
        # A fragment stability.py wrote (its cells escaped there): the one pre-built HTML on the page.
        extra["stability"] = Markup(stab.read_text())
    return extra


def _write_atomically(path: Path, text: str) -> None:
    """A temporary name, renamed: a report stopped while it writes leaves the previous file whole."""
    tmp = path.with_name(f"{path.name}.part{os.getpid()}")
    try:
        tmp.write_text(text)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


# Where the plan's estimates come from when no run of a series is in the cache: the committed
# headline of a report (a fresh clone's first report), wall time per scene and headline row.
PLAN_TIMES = ROOT / "docs" / "report_summary.json"


def _plan_estimate(name: str, label: str, spec: RunSpec, scene_file: str, known: list, committed: dict):
    """(seconds, how) for a report run not in the cache, or None: reference_build.estimate_seconds
    from the cache's entries, else the committed headline's wall time of its row (an MPS variant
    without one: the scene's seed MPS row's)."""
    est = reference_build.estimate_seconds(spec, scene_file, known)
    if est is not None:
        return est[0], f"from a cached run, {est[1]}"
    rows = (committed.get(name) or {}).get("methods", {})
    row = rows.get(label) or (rows.get("mps") if spec.method == "mps" else None)
    if row is None:
        return None
    return float(row["wall_time_s"]), f"as in the committed report of {committed.get('_date', '?')[:10]}"


def print_plan(scenes: dict[str, str]) -> float:
    """Before the first run: every run the report will make (the scene runs, the MPS variants, the
    homogeneity check's companions at 1/100 of the amplitude, the exact solutions), where each comes
    from (the cache, or to run with an estimate) and the estimated total. Returns the estimate (s)."""
    try:
        d = json.loads(PLAN_TIMES.read_text())
        committed = {k: (v or {}).get("headline") for k, v in d.get("scenes", {}).items()} | {
            "_date": d.get("generated", "?")}
    except (OSError, ValueError):
        committed = {}
    total, unknown, n_cached, n_run = 0.0, 0, 0, 0
    lines = []
    for name, scene_file in scenes.items():
        known = reference_build.cached_wall_times(name)
        # (label, what, the run, the run its estimate is of): each run of report_specs and its
        # homogeneity companion, then the finer headline runs (finer_specs).
        runs = [(label, what, sp, spec) for label, spec in report_specs(name, scene_file).items()
                for what, sp in (("", spec), (" at 1/100 of the amplitude", homogeneity.scaled_spec(spec)))]
        runs += [(label, "", spec, spec) for label, spec in finer_specs(name, scene_file).items()]
        for label, what, sp, spec in runs:
            if cache_path(sp).exists():
                n_cached += 1
                lines.append(f"  {name}/{label}{what}: cached")
                continue
            n_run += 1
            est = _plan_estimate(name, label, spec, scene_file, known, committed)
            total += est[0] if est else 0.0
            unknown += est is None
            lines.append(f"  {name}/{label}{what}: to run, " + (
                f"about {reference_build._duration(est[0])} ({est[1]})" if est else "no estimate"))
        if name in config.EXACT_SCENES:
            try:
                cached = exact.cached_exact_path(ROOT / scene_file, results_dir()).exists()
            except OSError:
                continue
            if not cached:
                total += 20.0
            lines.append(f"  {name}/exact solution: " + ("cached" if cached else "to compute, about 20 s"))
    print(f"[report] plan: {n_cached + n_run} runs, {n_cached} cached, {n_run} to run; about "
          f"{reference_build._duration(total)} of computing" + (f" ({unknown} runs without an estimate)" if unknown else "")
          + ", then the analysis and figures", file=sys.stderr)
    for line in lines:
        print(line, file=sys.stderr)
    sys.stderr.flush()
    return total


def main(args) -> int:
    out_dir = Path(args.out) if args.out else ROOT / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    notes: list[str] = []
    warnings: list[str] = []
    all_scenes = config.CI_REPORT_SCENES if args.ci else config.REPORT_SCENES
    unknown = [s for s in (args.scenes or []) if s not in all_scenes]
    if unknown:
        raise SystemExit(f"report: --scene: unknown {unknown}; known: {list(all_scenes)}")
    scenes = {k: v for k, v in all_scenes.items() if not args.scenes or k in args.scenes}
    counter = {"n": 0}
    # the scene runs (and on an exact scene its MPS variants); the reference levels come from the stored files
    # (each twice: the homogeneity check reruns it at 1/100 of the amplitude)
    total = sum(2 * len(report_specs(n, f)) + len(finer_specs(n, f)) for n, f in scenes.items())
    print_plan(scenes)

    _computing["s"] = 0.0

    def progress(spec: RunSpec, label: str):
        counter["n"] += 1
        cached = cache_path(spec).exists()
        print(f"[report {counter['n']}/{total}] {label}: {spec.describe()}"
              + (" (cached)" if cached else ""), file=sys.stderr, flush=True)
        with computing():
            return run(spec, threads=args.threads, show_progress=not args.quiet)

    summary = {"generated": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
               "scenes": {}}
    page_scenes = []
    for name, scene_file in scenes.items():
        s, headline, section = build_scene(name, scene_file, out_dir, notes, progress, strict=args.strict,
                                           warnings=warnings)
        summary["scenes"][name] = s
        page_scenes.append({"headline": headline, "section": section})
    extra = extra_sections(out_dir, summary)
    summary["notes"] = notes
    summary["warnings"] = warnings
    summary["report_wall_time_s"] = time.monotonic() - t0
    # The wall time split: computing what is analysed (solver runs, exact solutions, Fourier
    # tables; or fetching them from the cache) and the rest, the report's own analysis and drawing.
    summary["report_computing_time_s"] = _computing["s"]
    summary["report_analysis_time_s"] = summary["report_wall_time_s"] - _computing["s"]
    page = {"notes": notes + warnings, "scenes": page_scenes, "extra": extra,
            "generated": summary["generated"], "wall_time_s": summary["report_wall_time_s"]}
    _write_atomically(out_dir / "summary.json", json.dumps(summary, indent=1, default=float))
    _write_atomically(out_dir / "index.html", render_page(page))
    print(f"[report] wrote {out_dir / 'index.html'} and summary.json in "
          f"{summary['report_wall_time_s']:.0f} s (computing {summary['report_computing_time_s']:.0f} s, analysis and "
          f"drawing {summary['report_analysis_time_s']:.0f} s)", file=sys.stderr)
    for n in notes:
        print(f"[report] note: {n}", file=sys.stderr)
    for n in warnings:
        print(f"[report] warning: {n}", file=sys.stderr)
    return 0 if not notes else 1
