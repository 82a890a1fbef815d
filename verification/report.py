"""`./suite report`: the three solvers on the built-in scenes against the reference, written as
report/index.html (self-contained), report/summary.json and the figures as PNG files."""
from __future__ import annotations

import base64
import datetime
import html
import json
import sys
import time
from pathlib import Path

import numpy as np

from verification import config, figures
from verification.christoffel import Material, group_velocity
from verification.metrics import ComparisonError, compare
from verification.results import RunResults
from verification.runner import ROOT, RunSpec, SolverFailed, cache_path, cached_runs, run

SETTINGS_KEYS = ("method", "spacing", "dt", "stable_dt", "courant", "n_steps", "n_unknowns",
                 "threads", "wall_time_s", "setup_time_s", "degree", "re_over_l0", "n0", "rotation",
                 "version")


def errors_against(run_: RunResults, ref: RunResults, end: float) -> dict:
    out = {}
    for name, tr in ref.receivers.items():
        if name not in run_.receivers:
            raise ComparisonError(f"{run_.path.name}: receiver {name} missing")
        out[name] = compare(run_.receivers[name], tr, end).as_dict()
    return out


def front_reach(profile: np.ndarray, x: np.ndarray, threshold: float) -> float | None:
    """Furthest coordinate where |u| exceeds `threshold` (relative to the profile's max)."""
    if profile.max() <= 0:
        return None
    above = np.nonzero(profile >= threshold * profile.max())[0]
    return float(x[above[-1]]) if len(above) else None


def wavefront_errors(r: RunResults, material: Material, xs: float, half_patch: float,
                     width: float, threshold: float = 0.02) -> dict:
    """Front reach along x1 (top face, from the patch edge) and x3 (below the patch centre) in
    each snapshot, against the Christoffel qP group velocity; a snapshot counts along x1 only
    while the predicted front has not reached the side face."""
    v_x1 = group_velocity(material, 0.0, "qP")[0]
    v_x3 = group_velocity(material, np.pi / 2, "qP")[1]
    rel_x1, rel_x3, rows = [], [], []
    for s in r.snapshots:
        mag = s.magnitude
        i_src = int(np.argmin(np.abs(r.snapshot_x1 - xs)))
        right = r.snapshot_x1 >= xs
        reach1 = front_reach(mag[0, right], r.snapshot_x1[right] - xs - half_patch, threshold)
        reach3 = front_reach(mag[:, i_src], r.snapshot_x3, threshold)
        pred1, pred3 = s.t * v_x1, s.t * v_x3
        row = {"t": s.t, "reach_x1": reach1, "predicted_x1": pred1, "reach_x3": reach3,
               "predicted_x3": pred3}
        if reach1 is not None and pred1 + xs + half_patch < width:
            rel_x1.append((reach1 - pred1) / pred1)
        if reach3 is not None and pred3 < r.snapshot_x3[-1]:
            rel_x3.append((reach3 - pred3) / pred3)
        rows.append(row)
    return {"qP_x1_rel": float(np.mean(rel_x1)) if rel_x1 else None,
            "qP_x3_rel": float(np.mean(rel_x3)) if rel_x3 else None,
            "threshold": threshold, "per_snapshot": rows}


def run_settings(r: RunResults) -> dict:
    return {k: r.attrs[k] for k in SETTINGS_KEYS if k in r.attrs}


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(path.stem)}">'


def _fmt(x, spec=".3g"):
    if x is None:
        return "–"
    if isinstance(x, float):
        return format(x, spec)
    return html.escape(str(x))


def _table(header: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def build_scene(name: str, scene_file: str, out_dir: Path, notes: list[str], progress) -> tuple[dict, list[str]]:
    """Run, compare and draw one scene; returns its summary entry and its HTML section."""
    table = config.scene_table(scene_file)
    end = config.end_time(scene_file)
    material = Material.from_scene(table)
    specs: dict[str, RunSpec] = dict(config.scene_runs(scene_file))
    specs["reference"] = config.reference_spec(scene_file)
    specs["crosscheck"] = config.crosscheck_spec(scene_file)
    results: dict[str, RunResults] = {}
    for key, spec in specs.items():
        try:
            results[key] = progress(spec, f"{name}/{key}")
        except (SolverFailed, FileNotFoundError) as e:
            notes.append(f"{name}: {key} did not run: {e}")
    summary: dict = {}
    section = [f"<h2>{html.escape(name)}</h2>"]
    ref = results.get("reference")
    if ref is not None:
        summary["reference"] = {"method": "fem", "spacing": ref.attrs["spacing"],
                                "degree": ref.attrs.get("degree")}
    runs_summary = {}
    error_rows = []
    for key in ("mps", "efit", "fem"):
        if key not in results:
            continue
        r = results[key]
        entry = {"spacing": r.attrs["spacing"], "wall_time_s": r.attrs["wall_time_s"],
                 "n_unknowns": r.attrs["n_unknowns"], "dt": r.attrs["dt"]}
        if ref is not None:
            entry["errors"] = errors_against(r, ref, end)
            for rec, e in entry["errors"].items():
                error_rows.append([key, rec, e["rel_l2"], e["rel_l2_abs"], e["peak_rel"],
                                   e["shift_s"] * 1e9, e["correlation"], e["envelope_misfit"],
                                   e["phase_misfit"], r.attrs["wall_time_s"], r.attrs["n_unknowns"],
                                   r.attrs["dt"] * 1e9])
        runs_summary[key] = entry
    summary["runs"] = runs_summary
    if ref is not None and "fem" in results:
        summary["reference_self_convergence"] = errors_against(results["fem"], ref, end)
    if ref is not None and "crosscheck" in results:
        unc = errors_against(results["crosscheck"], ref, end)
        summary["reference_uncertainty"] = unc
        section.append(
            f"<p>Reference: FEM, cell {ref.attrs['spacing'] * 1e3:.3g} mm, degree "
            f"{ref.attrs.get('degree')}. Its uncertainty (EFIT at "
            f"{results['crosscheck'].attrs['spacing'] * 1e3:.3g} mm against it): rel-L2 at A = "
            f"<b>{unc['A']['rel_l2']:.3%}</b>"
            + (" — <b>above the 0.5 % target</b>" if unc["A"]["rel_l2"] > 0.005 else "") + ". "
            + (f"FEM at the scene's cell size against it: rel-L2 at A = "
               f"{summary['reference_self_convergence']['A']['rel_l2']:.3%}."
               if "reference_self_convergence" in summary else "") + "</p>")
    receivers = list(ref.receivers) if ref is not None else []
    if receivers:
        p = figures.traces_figure({k: v for k, v in results.items()}, receivers,
                                  out_dir / f"{name}_traces.png",
                                  f"{name}: displacement at the receivers (first column: the seed's Fig. 2)")
        section.append(_img(p))
    if error_rows:
        section.append("<h3>Errors against the reference</h3>")
        section.append(_table(["method", "receiver", "rel-L2 (u)", "rel-L2 |u|", "peak err",
                               "shift (ns)", "corr", "env. misfit", "phase misfit", "wall (s)",
                               "unknowns", "dt (ns)"], error_rows))
    if any(r.snapshots for r in results.values()):
        xs = table["source"]["center"]
        p = figures.group_velocity_figure(material, out_dir / f"{name}_group_velocity.png",
                                          f"{name}: group-velocity curves (seed Fig. 1(b))")
        section.append(_img(p))
        snaps = {k: v for k, v in results.items() if v.snapshots and k in ("mps", "efit", "fem", "reference")}
        p = figures.snapshots_figure(snaps, material, xs, out_dir / f"{name}_snapshots.png",
                                     f"{name}: |u| snapshots (seed Fig. 3)")
        section.append(_img(p))
        if "reference" in snaps and len(snaps) > 1:
            p = figures.difference_figure(snaps, "reference", out_dir / f"{name}_differences.png",
                                          f"{name}: difference maps")
            section.append(_img(p))
        fronts = {}
        for k in ("mps", "efit", "fem"):
            if k in results and results[k].snapshots:
                fronts[k] = wavefront_errors(results[k], material, xs, 0.5 * table["source"]["width"],
                                             table["domain"]["width"])
        summary["wavefronts"] = fronts
        section.append("<h3>qP front reach against Christoffel</h3>")
        section.append(_table(["method", "qP along x1 (rel)", "qP along x3 (rel)"],
                              [[k, v["qP_x1_rel"], v["qP_x3_rel"]] for k, v in fronts.items()]))
    # Speed against error over every run the cache holds for this scene.
    if ref is not None:
        points = []
        for spec, r in cached_runs(table["name"]):
            if r.path == ref.path:
                continue
            try:
                e = compare(r.receivers["A"], ref.receivers["A"], end)
            except (ComparisonError, KeyError):
                continue
            points.append({"method": spec.method, "rel_l2": e.rel_l2,
                           "wall_time_s": r.attrs["wall_time_s"],
                           "label": f"{r.attrs['spacing'] * 1e3:.3g}mm"})
        if points:
            p = figures.speed_error_figure(points, out_dir / f"{name}_speed_vs_error.png",
                                           f"{name}: wall time against error at A")
            section.append("<h3>Speed against error</h3>")
            section.append(_img(p))
        summary["speed_vs_error"] = points
    section.append("<h3>Run settings</h3>")
    rows = [[k] + [run_settings(r).get(c) for c in SETTINGS_KEYS[1:]] for k, r in results.items()]
    section.append(_table(["run"] + list(SETTINGS_KEYS[1:]), rows))
    summary["run_files"] = {k: str(r.path.relative_to(ROOT)) if r.path.is_relative_to(ROOT)
                            else str(r.path) for k, r in results.items()}
    return summary, section


def extra_sections(out_dir: Path, summary: dict) -> list[str]:
    """What other commands left in results/: convergence studies, benchmarks, stability table."""
    from verification.runner import results_dir
    res = results_dir()
    sections = []
    conv = sorted(res.glob("convergence_*.json"))
    if conv:
        sections.append("<h2>Convergence studies</h2>")
        summary["convergence"] = {}
        for c in conv:
            data = json.loads(c.read_text())
            summary["convergence"][c.stem] = {"observed_order_A": data["observed_order_A"],
                                              "rows": [{k: r[k] for k in ("series", "spacing", "rel_l2",
                                                                          "wall_time_s", "n_unknowns")}
                                                       for r in data["rows"]]}
            png = c.with_suffix(".png")
            sections.append(f"<h3>{html.escape(c.stem)}</h3>")
            if png.exists():
                target = out_dir / png.name
                target.write_bytes(png.read_bytes())
                sections.append(_img(target))
            sections.append(_table(["series", "spacing (mm)", "rel-L2 A", "peak err A", "shift A (ns)",
                                    "wall (s)", "unknowns"],
                                   [[r["series"], r["spacing"] * 1e3, r["errors"]["A"]["rel_l2"],
                                     r["errors"]["A"]["peak_rel"], r["errors"]["A"]["shift_s"] * 1e9,
                                     r["wall_time_s"], r["n_unknowns"]] for r in data["rows"]]))
            sections.append("<p>Observed order at A: " + ", ".join(
                f"{html.escape(k)}: {v:.2f}" for k, v in data["observed_order_A"].items() if v is not None) + "</p>")
    bench_file = res / "bench.json"
    if bench_file.exists():
        b = json.loads(bench_file.read_text())
        summary["bench"] = {k: v for k, v in b.items() if k != "raw"}
        sections.append("<h2>Kernel throughput against the hardware bound</h2>")
        sections.append(f"<p>Triad bandwidth {_fmt(b.get('bandwidth_GBps'))} GB/s; peak assumed "
                        f"{_fmt(b.get('peak_gflops'))} GFLOP/s ({html.escape(b.get('peak_assumption', ''))}).</p>")
        rows = [[k, v.get("updates_per_s"), v.get("bytes_per_update"), v.get("flops_per_update"),
                 v.get("bound_updates_per_s"), v.get("bound_kind"), v.get("ratio"), v.get("scaling_1_to_2")]
                for k, v in b["solvers"].items() if "missing" not in v]
        sections.append(_table(["solver", "updates/s", "bytes/update", "flops/update", "bound", "bound by",
                                "ratio", "1→2 threads"], rows))
    stab = out_dir / "stability.html"
    if stab.exists():
        sections.append("<h2>Stability on hard cases</h2>")
        sections.append(stab.read_text())
    return sections


CSS = """body{font-family:sans-serif;max-width:1400px;margin:auto;padding:1em}
table{border-collapse:collapse;font-size:12px;margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 6px}
img{max-width:100%;display:block;margin:0.5em 0}.note{color:#a00}"""


# Records on <body> how many figures the browser loaded (read by the headless-Chromium test).
IMAGE_CHECK = """<script>window.addEventListener('load', () => {
  const im = Array.from(document.images);
  document.body.setAttribute('data-images', im.length);
  document.body.setAttribute('data-images-loaded', im.filter(i => i.complete && i.naturalWidth > 0).length);
});</script>"""


def main(args) -> int:
    out_dir = Path(args.out) if args.out else ROOT / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    notes: list[str] = []
    all_scenes = config.CI_REPORT_SCENES if args.ci else config.REPORT_SCENES
    unknown = [s for s in (args.scenes or []) if s not in all_scenes]
    if unknown:
        raise SystemExit(f"report: --scene: unknown {unknown}; known: {list(all_scenes)}")
    scenes = {k: v for k, v in all_scenes.items() if not args.scenes or k in args.scenes}
    counter = {"n": 0}
    total = len(scenes) * 5

    def progress(spec: RunSpec, label: str):
        counter["n"] += 1
        cached = cache_path(spec).exists()
        print(f"[report {counter['n']}/{total}] {label}: {spec.describe()}"
              + (" (cached)" if cached else ""), file=sys.stderr, flush=True)
        return run(spec, threads=args.threads, show_progress=not args.quiet)

    summary = {"generated": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
               "scenes": {}}
    body = ["<h1>Verification report: MPS against EFIT and FEM</h1>"]
    for name, scene_file in scenes.items():
        s, section = build_scene(name, scene_file, out_dir, notes, progress)
        summary["scenes"][name] = s
        body += section
    body += extra_sections(out_dir, summary)
    summary["notes"] = notes
    summary["report_wall_time_s"] = time.monotonic() - t0
    if notes:
        body.insert(1, "<ul class='note'>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    body.append(f"<p>Generated {summary['generated']} in {summary['report_wall_time_s']:.0f} s.</p>")
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    (out_dir / "index.html").write_text(
        f"<!doctype html><html><head><meta charset='utf-8'><title>Verification report</title>"
        f"<style>{CSS}</style>{IMAGE_CHECK}</head><body>{''.join(body)}</body></html>")
    print(f"[report] wrote {out_dir / 'index.html'} and summary.json in "
          f"{summary['report_wall_time_s']:.0f} s", file=sys.stderr)
    for n in notes:
        print(f"[report] note: {n}", file=sys.stderr)
    return 0 if not notes else 1
