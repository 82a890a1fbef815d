"""`./suite reference build | verify | show [--scene S]`: a scene's reference as data.

* build: the scene's level runs (FEM reference and EFIT cross-check, config.level_specs), each
  taken from the level cache (results/levels, keyed by the solver's numerics version) or from the
  scene's current stored reference when it holds the same run at the same numerics version, and
  computed otherwise; then the extrapolations, the uncertainty figures and the diagnostics, all
  written to verification/references/<scene>.h5 (verification/truth/reference_file.py). Before it
  starts a run it lists the runs it will make with an estimate of each one's time.
* verify: reruns the coarsest level of each method and compares it with the stored level at the
  regression tier (tiers.REGRESSION): the stored reference is still what the solvers compute.
* show: what a stored reference holds (levels, provenance, uncertainty), and whether it is stale.

The report and the convergence studies read the stored file (`load`) and never build levels.

The uncertainty criterion (per receiver, each figure with the target UNCERTAINTY_TARGET):
  (a) rel_l2_crosscheck_band: the cross-check minus the reference within the band the cross-check
      resolves, [0, crosscheck_band_hz], where the finest EFIT level's own grid phase error over
      the straight ray from the patch centre to the receiver stays within
      dispersion.PHASE_TOLERANCE_RAD for both qP and qS (as a share of the reference's norm);
  (b) rel_l2_self: the FEM reference's own convergence over the whole band, the larger of its
      finest run against its extrapolation (rel_l2_self_finest) and its last level difference
      (rel_l2_self_last_difference, in the reference's norm);
  rel_l2 is the larger of (a) and (b). The full-band gap (rel_l2_full_band_gap) stays as a
  diagnostic: above the band edge it measures EFIT's own grid dispersion, not the reference.
"""
from __future__ import annotations

import dataclasses
import datetime
import json
import math
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from verification.analysis import tiers
from verification.runs import config, executors
from verification.analysis.christoffel import Material
from verification.analysis.dispersion import PHASE_TOLERANCE_RAD, efit_phase_errors, resolved_band_edge
from verification.analysis.metrics import compare, errors_against, same_axis_rel_l2
from verification.runs.methods import registry
from verification.analysis.reference import band_split, direct_window_end, reference_diagnostics, richardson
from verification.truth.reference_file import (KINDS, Level, ReferenceFileError, StoredReference, read_reference,
                                         reference_path, write_reference)
from verification.analysis.results import RunResults, read_results
from verification.runs.methods import shown
from verification.runs.runner import (ROOT, RunSpec, SolverFailed, cache_path, commit, numerics_version, read_cached,
                                 results_dir, run, run_all)

UNCERTAINTY_TARGET = 0.005


class ReferenceMissing(RuntimeError):
    """A scene without a usable stored reference: the message names the command that builds one."""


def known_scenes() -> dict[str, str]:
    return {**config.REPORT_SCENES, **config.CI_REPORT_SCENES}


def resolve_scene(scene: str) -> tuple[str, str]:
    """(name, scene file) of a built-in scene's name or of a scene file."""
    if scene in known_scenes():
        return scene, known_scenes()[scene]
    p = Path(scene)
    if not (p if p.is_absolute() else ROOT / p).is_file():
        raise SystemExit(f"reference: --scene: no scene named or at '{scene}' (known: {', '.join(known_scenes())})")
    return config.scene_table(scene)["name"], scene


def build_command(name: str, scene_file: str | None = None) -> str:
    """The command that builds a scene's reference (by name for a built-in scene, else by file)."""
    return f"./suite reference build --scene {name if name in known_scenes() or not scene_file else scene_file}"


# --- the analysis (pure: level runs in, reference and figures out) ---------------------------

@dataclasses.dataclass
class Analysis:
    reference: RunResults
    crosscheck: RunResults | None
    extrapolations: dict[str, dict | None]
    summary: dict


def _by_spacing(runs: list[RunResults]) -> list[RunResults]:
    return sorted(runs, key=lambda r: -float(r.attrs["spacing"]))


def uncertainty_figures(table: dict, ref: RunResults, cross: RunResults, fem: list[RunResults],
                        efit: list[RunResults], fem_extrapolated: bool, end: float) -> dict:
    """Per receiver: (a), (b), rel_l2 and the full-band gap (module docstring)."""
    material = Material.from_scene(table)
    src = (table["source"]["center"], 0.0)
    fem, efit = _by_spacing(fem), _by_spacing(efit)
    h, dt = float(efit[-1].attrs["spacing"]), float(efit[-1].attrs["dt"])
    out = {}
    for rec in table["receivers"]:
        name = rec["name"]
        r, c = ref.receivers[name], cross.receivers[name]
        edge = resolved_band_edge(material, h, dt, src, (rec["x1"], rec["x3"]))
        band = band_split(c, r, end, edges=(0.0, edge, math.inf))[0]["difference"]
        last = band_split(fem[-2].receivers[name], fem[-1].receivers[name], end, edges=(0.0, math.inf),
                          norm_of=r)[0]["difference"]
        finest = compare(fem[-1].receivers[name], r, end).rel_l2 if fem_extrapolated else None
        self_ = max(last, finest or 0.0)
        value = max(band, self_)
        out[name] = {"rel_l2": value, "rel_l2_crosscheck_band": band, "crosscheck_band_hz": edge,
                     "rel_l2_self": self_, "rel_l2_self_finest": finest, "rel_l2_self_last_difference": last,
                     "rel_l2_full_band_gap": compare(c, r, end).rel_l2, "target": UNCERTAINTY_TARGET,
                     "within_target": bool(value <= UNCERTAINTY_TARGET),
                     "phase_tolerance_rad": PHASE_TOLERANCE_RAD}
    return out


def diagnostics(table: dict, fem: list[RunResults], efit: list[RunResults], ref: RunResults,
                cross: RunResults, end: float) -> dict:
    """reference.reference_diagnostics at receiver A (the first receiver if there is no A), its
    direct-P window ending halfway between the qP and qS arrivals from the patch centre, with
    EFIT's analytic phase error per level."""
    recs = {r["name"]: r for r in table["receivers"]}
    rec = recs.get("A") or next(iter(recs.values()))
    material, src_xy, rec_xy = Material.from_scene(table), (table["source"]["center"], 0.0), (rec["x1"], rec["x3"])
    diag = reference_diagnostics({registry().reference: fem, registry().crosscheck: efit}, ref, cross, rec["name"], end,
                                 direct_window_end(material, src_xy, rec_xy))
    diag["efit_dispersion"] = efit_phase_errors(
        material, [(float(r.attrs["spacing"]), float(r.attrs["dt"])) for r in _by_spacing(efit)], src_xy, rec_xy)
    return diag


def analyse(table: dict, fem: list[RunResults], efit: list[RunResults], end: float) -> Analysis:
    """The reference (FEM levels, Richardson), the cross-check (EFIT levels), and the summary: the
    uncertainty figures per receiver, the finest runs' errors, the diagnostics."""
    if len(fem) != 3:
        raise ValueError(f"the reference needs three FEM levels, got {len(fem)}")
    ref, ex_ref = richardson(fem, end)
    summary: dict = {"reference": {"method": registry().reference, "spacings": ex_ref.spacings, "degree": ref.attrs.get("degree"),
                                   "kind": "richardson" if ex_ref.extrapolated else "finest run",
                                   "note": ex_ref.note},
                     "finest_fem_run": errors_against(_by_spacing(fem)[-1], ref, end)}
    extrapolations = {"reference": ex_ref.as_dict(), "crosscheck": None}
    cross = None
    if len(efit) == 3:
        cross, ex_cross = richardson(efit, end)
        extrapolations["crosscheck"] = ex_cross.as_dict()
        summary["crosscheck"] = {"method": registry().crosscheck, "spacings": ex_cross.spacings, "note": ex_cross.note,
                                 "kind": "richardson" if ex_cross.extrapolated else "finest run"}
        summary["uncertainty"] = uncertainty_figures(table, ref, cross, fem, efit, ex_ref.extrapolated, end)
        summary["finest_efit_run"] = errors_against(_by_spacing(efit)[-1], ref, end)
        summary["diagnostics"] = diagnostics(table, fem, efit, ref, cross, end)
    return Analysis(ref, cross, extrapolations, summary)


# --- collecting the level runs ----------------------------------------------------------------

def _same_run(a: RunSpec, b: RunSpec) -> bool:
    da, db = dataclasses.asdict(a), dataclasses.asdict(b)
    da.pop("scene"), db.pop("scene")
    return da == db


def _stored_level(stored: StoredReference | None, kind: str, spec: RunSpec, scene_text: str) -> Level | None:
    """The stored reference's level of the same run, when it is current (same scene text, same
    settings, the solver's current numerics version)."""
    if stored is None or stored.scene_toml != scene_text:
        return None
    for lv in stored.levels.get(kind, []):
        if _same_run(lv.spec, spec) and lv.run.attrs.get("numerics_version") == numerics_version(spec.method):
            return lv
    return None


def _cached_level(spec: RunSpec) -> Level | None:
    """The level cache's run of `spec`, when it holds one whose checksum matches (a damaged entry
    is set aside, named in a warning line, and the level computed again)."""
    path = cache_path(spec, keyed="numerics")
    r = read_cached(spec, keyed="numerics")
    if r is None:
        return None
    meta = path.with_suffix(".json")
    try:
        provenance = json.loads(meta.read_text()).get("provenance", {}) if meta.exists() else {}
    except (OSError, ValueError, AttributeError):
        provenance = {}  # the provenance is a description; the run itself passed its checksum
    return Level(spec, r, provenance)


def _known_times(name: str, stored: StoredReference | None) -> list[tuple[RunSpec, float]]:
    """(spec, wall time) of every level run whose cost is known: the stored reference's levels and
    the level cache's entries."""
    known = [(lv.spec, float(lv.run.attrs["wall_time_s"])) for lvs in (stored.levels.values() if stored else [])
             for lv in lvs]
    return known + cached_wall_times(name, ("levels",))


def cached_wall_times(name: str, folders=("cache", "levels")) -> list[tuple[RunSpec, float]]:
    """(spec, wall time) of the scene's entries in the results folders, from their metadata alone
    (no results file is opened: checking and setting aside a damaged entry is the run's business)."""
    known = []
    for meta in sorted(m for folder in folders for m in (results_dir() / folder / name).glob("*.json")):
        try:
            d = json.loads(meta.read_text())
            wall = d.get("provenance", {}).get("wall_time_s")
            d.pop("harness_wall_s", None), d.pop("provenance", None)
            if wall is not None:
                known.append((RunSpec(**(d | {"extra": tuple(d.get("extra", ()))})), float(wall)))
        except (OSError, ValueError, TypeError):
            continue
    return known


def estimate_seconds(spec: RunSpec, scene_file: str, known: list[tuple[RunSpec, float]]) -> tuple[float, str] | None:
    """The wall time of `spec` from a known run: the same run's, else the nearest spacing of the
    same method and settings scaled by (h_known / h)^3 (cells or DoFs ~ h^-2, steps ~ h^-1)."""
    def spacing(s: RunSpec) -> float:
        return s.spacing if s.spacing is not None else config.scene_spacing(scene_file, s.method)
    h = spacing(spec)
    same = [(s, w) for s, w in known if s.method == spec.method and s.extra == spec.extra
            and s.courant == spec.courant and s.ranks == spec.ranks]
    if not same:
        return None
    s, w = min(same, key=lambda sw: abs(math.log(spacing(sw[0]) / h)))
    hk = spacing(s)
    if math.isclose(hk, h, rel_tol=1e-9):
        return w, "measured"
    return w * (hk / h) ** 3, f"scaled from {hk * 1e3:g} mm"


def _duration(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else (f"{s / 60:.0f} min" if s < 7200 else f"{s / 3600:.1f} h")


def collect_levels(name: str, scene_file: str, stored: StoredReference | None, threads: int | None = None,
                   show_progress: bool = True, dry_run: bool = False,
                   executor=None, rerun: tuple[str, ...] = ()) -> dict[str, list[Level]] | None:
    """Every level run of the scene: cached, stored or computed (listed with estimates first). The
    levels of the methods in `rerun` are computed again whatever is cached or stored (a faster
    solver of the same numerics version: the same results, new wall times in the provenance)."""
    scene_text = (ROOT / scene_file if not Path(scene_file).is_absolute() else Path(scene_file)).read_text()
    plan = []
    for kind, method in KINDS.items():
        for spec in config.level_specs(scene_file, method):
            if method in rerun:
                if not dry_run:
                    for old in (cache_path(spec, "numerics"), cache_path(spec, "numerics").with_suffix(".json")):
                        old.unlink(missing_ok=True)
                plan.append((kind, spec, None, None))
                continue
            lv = _cached_level(spec)
            where = "cached (results/levels)" if lv else None
            if lv is None and (lv := _stored_level(stored, kind, spec, scene_text)) is not None:
                where = "in the stored reference"
            plan.append((kind, spec, lv, where))
    known = _known_times(name, stored)
    to_run = [(kind, spec) for kind, spec, lv, _ in plan if lv is None]
    print(f"[reference] {name}: {len(plan)} level runs, {len(to_run)} to compute", file=sys.stderr)
    total, unknown = 0.0, 0
    for kind, spec, lv, where in plan:
        if lv is not None:
            print(f"  {kind:10} {spec.describe():50} {where}", file=sys.stderr)
            continue
        est = estimate_seconds(spec, scene_file, known)
        total += est[0] if est else 0.0
        unknown += est is None
        print(f"  {kind:10} {spec.describe():50} to run: "
              + (f"about {_duration(est[0])} ({est[1]})" if est else "no estimate (no run of it known)"),
              file=sys.stderr)
    if to_run:
        print(f"[reference] {name}: about {_duration(total)} of computing for the runs with an estimate "
              f"(from runs on the machines that made them)" + (f", {unknown} without one" if unknown else ""),
              file=sys.stderr, flush=True)
    if dry_run:
        return None
    # The missing levels side by side on Slurm (runner.run_all), one after another here.
    run_all([(spec, {"threads": threads, "show_progress": show_progress, "label": f"{name}/{kind}",
                     "keyed": "numerics"}) for kind, spec, lv, _ in plan if lv is None], executor=executor)
    levels: dict[str, list[Level]] = {k: [] for k in KINDS}
    for kind, spec, lv, _ in plan:
        if lv is None:
            run(spec, threads=threads, show_progress=show_progress, label=f"{name}/{kind}", keyed="numerics",
                executor=executor)
            lv = _cached_level(spec)
        levels[kind].append(lv)
    return levels


def build(name: str, scene_file: str, threads: int | None = None, show_progress: bool = True,
          dry_run: bool = False, executor=None, rerun: tuple[str, ...] = ()) -> Path | None:
    path = reference_path(name)
    stored = None
    if path.exists():
        try:
            stored = read_reference(path)
        except ReferenceFileError as e:
            print(f"[reference] {e}: rebuilding it from its level runs", file=sys.stderr)
    t0 = time.monotonic()
    levels = collect_levels(name, scene_file, stored, threads, show_progress, dry_run, executor, rerun)
    if levels is None:
        return None
    table = config.scene_table(scene_file)
    end = config.end_time(scene_file)
    a = analyse(table, [lv.run for lv in levels["reference"]], [lv.run for lv in levels["crosscheck"]], end)
    versions = {}
    for kind, method in KINDS.items():
        v = {lv.run.attrs.get("numerics_version") for lv in levels[kind]}
        if len(v) != 1 or None in v:
            raise RuntimeError(f"{name}: the {method} levels carry numerics versions {sorted(map(str, v))}, not one")
        versions[method] = v.pop()
    built = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
             "commit": commit(), "host": platform.node(), "analysis_s": time.monotonic() - t0}
    ref = StoredReference(path=path, scene=name, scene_toml=(ROOT / scene_file).read_text(), end=end,
                          reference=a.reference, crosscheck=a.crosscheck, extrapolations=a.extrapolations,
                          levels=levels, numerics_versions=versions, built=built, summary=a.summary)
    write_reference(path, ref)
    print(f"[reference] wrote {shown(path)} "
          f"({path.stat().st_size / 1e6:.1f} MB)", file=sys.stderr)
    for rec, u in a.summary.get("uncertainty", {}).items():
        print(f"[reference] {name} {rec}: uncertainty {u['rel_l2']:.3%} (cross-check band 0-"
              f"{u['crosscheck_band_hz'] / 1e6:.2f} MHz: {u['rel_l2_crosscheck_band']:.3%}; FEM self "
              f"{u['rel_l2_self']:.3%}; full-band gap {u['rel_l2_full_band_gap']:.3%})", file=sys.stderr)
    return path


# --- reading it for the report and the studies ------------------------------------------------

def current_versions() -> dict[str, int]:
    return {m: numerics_version(m) for m in KINDS.values()}


def load(name: str, strict: bool = False, scene_file: str | None = None) -> tuple[StoredReference, list[str]]:
    """The scene's stored reference and the reasons it is stale (empty when current). Raises
    ReferenceMissing when there is none, it cannot be read, or it is stale under `strict`; its
    message names the command that builds one (`scene_file`: for a scene that is not built in)."""
    path = reference_path(name)
    if not path.exists():
        raise ReferenceMissing(f"{name}: no stored reference ({shown(path)}); "
                               f"build it with: {build_command(name, scene_file)}")
    try:
        stored = read_reference(path)
    except ReferenceFileError as e:
        raise ReferenceMissing(f"{e}; rebuild it with: {build_command(name, scene_file)}") from None
    reasons = stored.stale_reasons(current_versions())
    if reasons and strict:
        raise ReferenceMissing(f"{name}: the stored reference is stale ({'; '.join(reasons)}) and --strict "
                               f"refuses it; rebuild it with: {build_command(name, scene_file)}")
    return stored, reasons


# --- verify -----------------------------------------------------------------------------------

def verify_level(lv: Level, threads: int | None = None) -> list[tuple[str, float, bool]]:
    """Rerun a stored level (not through the cache) and compare it receiver by receiver with the
    stored histories: the same time axis, rel-L2 <= tiers.REGRESSION."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "level.h5"
        proc = subprocess.run(lv.spec.command(out, threads=threads), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
        if proc.returncode != 0:
            raise SolverFailed(lv.spec, proc.returncode, (proc.stderr.strip().splitlines() or ["?"])[-1])
        now = read_results(out)
    rows = []
    for n, tr in lv.run.receivers.items():
        rel = same_axis_rel_l2(now.receivers[n], tr) if n in now.receivers else math.inf
        rows.append((n, rel, rel <= tiers.REGRESSION))
    return rows


def verify(name: str, threads: int | None = None) -> bool:
    stored, reasons = load(name)
    if reasons:
        print(f"[verify] {name}: stale ({'; '.join(reasons)}): the rerun is expected to differ", file=sys.stderr)
    ok = True
    for kind, levels in stored.levels.items():
        lv = levels[0]
        t0 = time.monotonic()
        print(f"[verify] {name}: rerunning the coarsest {kind} level, {lv.spec.describe()} (stored: "
              f"{lv.provenance.get('wall_time_s', float('nan')):.0f} s on {lv.provenance.get('host', '?')})",
              file=sys.stderr, flush=True)
        for rec, rel, good in verify_level(lv, threads):
            ok &= good
            print(f"{'ok  ' if good else 'FAIL'} {name}/{kind}/{rec}: rel-L2 against the stored level "
                  f"{rel:.3e} (tolerance {tiers.REGRESSION:.0e}, {time.monotonic() - t0:.0f} s)")
    return ok


# --- show -------------------------------------------------------------------------------------

def show(name: str) -> None:
    stored, reasons = load(name)
    print(f"{name}: {shown(stored.path)}, built "
          f"{stored.built.get('date')} at {stored.built.get('commit')} on {stored.built.get('host')}; numerics "
          f"versions {stored.numerics_versions}" + (f"; STALE: {'; '.join(reasons)}" if reasons else "; current"))
    for kind, levels in stored.levels.items():
        for lv in levels:
            p = lv.provenance
            print(f"  {kind:10} {lv.spec.describe():50} {p.get('wall_time_s', float('nan')):8.0f} s  "
                  f"{p.get('date', '?')}  {p.get('host', '?')}  {p.get('commit', '?')}")
    for rec, u in stored.summary.get("uncertainty", {}).items():
        print(f"  {rec}: uncertainty {u['rel_l2']:.3%} = max((a) {u['rel_l2_crosscheck_band']:.3%} below "
              f"{u['crosscheck_band_hz'] / 1e6:.2f} MHz, (b) {u['rel_l2_self']:.3%}); full-band gap "
              f"{u['rel_l2_full_band_gap']:.3%}")


def main(args) -> int:
    scenes = args.scenes or list(config.CI_REPORT_SCENES if args.ci else config.REPORT_SCENES)
    status = 0
    for scene in scenes:
        name, scene_file = resolve_scene(scene)
        try:
            if args.action == "build":
                build(name, scene_file, args.threads, not args.quiet, dry_run=args.dry_run,
                      executor=None if args.dry_run else executors.make(args.executor),
                      rerun=tuple(args.rerun or ()))
            elif args.action == "verify":
                status |= 0 if verify(name, args.threads) else 1
            else:
                show(name)
        except (ReferenceMissing, SolverFailed) as e:
            print(f"reference {args.action}: {e}", file=sys.stderr)
            status = 1
    return status


def add_arguments(p) -> None:
    p.add_argument("action", choices=("build", "verify", "show"))
    p.add_argument("--scene", dest="scenes", action="append",
                   help="a built-in scene's name or a scene file (repeatable; default: the report scenes)")
    p.add_argument("--ci", action="store_true", help="the coarse CI scenes instead of the report scenes")
    p.add_argument("--dry-run", action="store_true", help="build: list the runs and their estimates only")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--rerun", action="append", choices=sorted(set(KINDS.values())),
                   help="build: compute this method's levels again, whatever is cached or stored (repeatable; "
                        "for new wall times after a speed-up that kept the numerics version)")
    p.add_argument("--quiet", action="store_true", help="no solver progress lines")
    executors.add_argument(p)
