"""`./suite compare --scene S FILE...`: score receiver histories made anywhere against the best truth
the suite has for scene S.

The truth, receiver by receiver: the exact half-space solution where one applies (verification/truth/exact.py:
an isotropic plate under a traction or displacement patch), over that receiver's window (until a
reflection can reach it); else the scene's stored reference (verification/references/<scene>.h5, when
it was built on the same scene text) over the whole run; else the receiver is not scored, and when
no receiver has a truth the command stops with one line naming the command that builds one.

Inputs (verification/analysis/readers.py): the suite's results layout (HDF5), a folder of <receiver>.csv (or a
path with {receiver} in it), a folder of SPECFEM2D seismograms (NET.STA.BX?.semd) with the frame
mapping given by --frame and --time-shift. Each is scored with the report's measures
(metrics.compare: rel-L2, peak, shift, Kristeková envelope and phase misfits); several at different
spacings give an observed order; wall times put them on the speed-against-error plot. A frame
mapping that looks wrong (a component anti-correlated with the truth, an arrival shifted by a good
part of the pulse) is said on the terminal, in the summary and on the page.

Output (--out, default compare/<scene>/, replaced whole or not at all): summary.json, errors.csv (one
row a file and receiver), traces.png (|u|, u1, u3 against the truth: the seed's Fig. 2 in the first
column), speed_error.png when wall times are known, index.html. Bad input is one line and exit 2.
"""
from __future__ import annotations

import csv
import dataclasses
import datetime
import io
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from verification.analysis import metrics, readers
from verification.analysis.results import RunResults, Trace
from verification.truth.best import Truth, TruthError, scene_table, truth

EXIT_BAD_INPUT = 2
# A frame mapping looks wrong when a component that carries at least this share of the truth's norm
# anti-correlates with it below FLIPPED, or, for a text file (whose time axis the user maps), when
# the arrival is shifted by more than SHIFTED of the source's period (a coarse dispersive run lags
# by a tenth of it; a forgotten SPECFEM2D t0 is 1.2 periods).
CARRIES = 0.05
FLIPPED = -0.5
SHIFTED = 0.25


class CompareError(TruthError):
    """Bad input to the compare command (one line)."""


@dataclasses.dataclass
class Input:
    label: str
    source: str
    run: RunResults
    spacing: float | None
    wall_time_s: float | None
    series: str


def _csv_floats(text: str | None, n: int, option: str) -> list[float | None]:
    if text is None:
        return [None] * n
    items = [s.strip() for s in text.split(",")]
    if len(items) != n:
        raise CompareError(f"{option}: {len(items)} values for {n} files (one a file, in their order)")
    out = []
    for s in items:
        try:
            v = float(s) if s else None
        except ValueError:
            raise CompareError(f"{option}: '{s}' is not a number") from None
        if v is not None and not (np.isfinite(v) and v > 0):
            raise CompareError(f"{option}: {s} is not positive")
        out.append(v)
    return out


def load_inputs(files: list[str], receivers: list[str], args) -> list[Input]:
    frame = readers.Frame(time_shift=args.time_shift)
    if args.frame:
        frame = readers.parse_frame(args.frame, args.time_shift)
    stations = {}
    for item in args.station or []:
        rec, sep, sta = item.partition("=")
        if not sep or not rec or not sta:
            raise CompareError(f"--station: '{item}' is not RECEIVER=STATION")
        stations[rec] = sta
    spacings = _csv_floats(args.spacings, len(files), "--spacings")
    walls = _csv_floats(args.wall_times, len(files), "--wall-times")
    labels = [s.strip() for s in args.labels.split(",")] if args.labels else [None] * len(files)
    if len(labels) != len(files):
        raise CompareError(f"--labels: {len(labels)} labels for {len(files)} files")
    out = []
    for f, h, w, label in zip(files, spacings, walls, labels):
        run = readers.read_any(f, receivers, frame, stations)
        a = run.attrs
        h = h if h is not None else (float(a["spacing"]) if "spacing" in a else None)
        w = w if w is not None else (float(a["wall_time_s"]) if "wall_time_s" in a else None)
        stem = Path(f.replace("{receiver}", "")).name.removesuffix(".h5") or f
        label = label or (f"{a['method']} {stem}" if "method" in a else stem)
        out.append(Input(label, f, run, h, w, str(a.get("method", readers.detect(f)))))
    names = [i.label for i in out]
    for i, inp in enumerate(out):
        if names.count(inp.label) > 1:
            inp.label = f"{inp.label} #{i + 1}"
    return out


def suite_runs(scene_file: Path, methods: list[str], threads: int | None, quiet: bool) -> list[Input]:
    """The suite's own solvers on the scene at its resolutions (cached as every scene run)."""
    from verification.runs import config
    from verification.runs.runner import METHODS, RunSpec, run
    out = []
    for m in methods:
        if m not in METHODS:
            raise CompareError(f"--methods: '{m}' is not one of {', '.join(METHODS)}")
        spec = RunSpec(m, str(scene_file), ranks=config.ranks(m))
        r = run(spec, threads=threads, show_progress=not quiet, label="compare")
        out.append(Input(f"suite {m}", spec.describe(), r, float(r.attrs["spacing"]),
                         float(r.attrs["wall_time_s"]), f"suite {m}"))
    return out


def _component_correlations(a: Trace, b: Trace, end: float) -> dict[str, tuple[float, float]]:
    """Per component: (its share of the truth's norm, its zero-lag correlation with the truth's)."""
    t = metrics.common_axis(a, b, end)
    (a1, a3), (b1, b3) = metrics.resample(a, t), metrics.resample(b, t)
    total = np.sqrt(np.sum(b1 ** 2 + b3 ** 2))
    out = {}
    for name, x, y in (("u1", a1, b1), ("u3", a3, b3)):
        nx, ny = np.linalg.norm(x), np.linalg.norm(y)
        out[name] = (float(ny / total) if total > 0 else 0.0,
                     float(np.dot(x, y) / (nx * ny)) if nx > 0 and ny > 0 else 0.0)
    return out


def score(inputs: list[Input], tr: Truth, period: float | None) -> tuple[list[dict], list[str]]:
    rows, warnings = [], []
    for inp in inputs:
        errors, own = {}, []
        for rec, truth_trace in tr.traces.items():
            if rec not in inp.run.receivers:
                raise CompareError(f"{inp.source}: receiver {rec} missing (the truth has "
                                   f"{', '.join(tr.traces)}; the file has {', '.join(inp.run.receivers) or 'none'})")
            end = tr.windows[rec]
            a = inp.run.receivers[rec]
            try:
                e = metrics.compare(a, truth_trace, end).as_dict()
                corr = _component_correlations(a, truth_trace, end)
            except metrics.ComparisonError as err:
                raise CompareError(f"{inp.source}: receiver {rec}: {err}") from None
            errors[rec] = e | {"window_end_s": end, "truth": tr.kinds[rec],
                               "component_correlation": {c: v[1] for c, v in corr.items()}}
            for c, (share, r) in corr.items():
                if share >= CARRIES and r < FLIPPED:
                    own.append(f"{inp.label}: {c} at {rec} correlates at {r:+.2f} with the truth: its sign looks "
                               "flipped (check --frame)")
            if inp.series in ("csv", "specfem2d") and period and abs(e["shift_s"]) > SHIFTED * period:
                own.append(f"{inp.label}: at {rec} it arrives {abs(e['shift_s']) * 1e6:.3f} µs "
                           f"{'late' if e['shift_s'] > 0 else 'early'} ({abs(e['shift_s']) / period:.2f} of the "
                           "source's period): its time axis looks shifted (check --time-shift)")
        rows.append({"label": inp.label, "source": inp.source, "series": inp.series,
                     "format": inp.run.attrs.get("format", "results layout (HDF5)"),
                     "frame": inp.run.attrs.get("frame"), "spacing": inp.spacing, "wall_time_s": inp.wall_time_s,
                     "errors": errors, "warnings": own})
        warnings += own
    return rows, warnings


def orders(rows: list[dict], receivers: list[str]) -> dict[str, dict[str, float]]:
    """Observed order per series and receiver, where a series has two or more spacings."""
    out = {}
    for series in dict.fromkeys(r["series"] for r in rows):
        pts = [r for r in rows if r["series"] == series and r["spacing"]]
        if len({r["spacing"] for r in pts}) < 2:
            continue
        out[series] = {rec: metrics.observed_order([r["spacing"] for r in pts],
                                                   [r["errors"][rec]["rel_l2"] for r in pts])
                       for rec in receivers}
    return out


CSV_FIELDS = ("label", "receiver", "truth", "window_end_s", "rel_l2", "rel_l2_abs", "peak_rel", "shift_s",
              "correlation", "envelope_misfit", "phase_misfit", "spacing", "wall_time_s", "source")


def errors_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    for r in rows:
        for rec, e in r["errors"].items():
            w.writerow([r["label"], rec, e["truth"], e["window_end_s"], e["rel_l2"], e["rel_l2_abs"], e["peak_rel"],
                        e["shift_s"], e["correlation"], e["envelope_misfit"], e["phase_misfit"],
                        "" if r["spacing"] is None else r["spacing"],
                        "" if r["wall_time_s"] is None else r["wall_time_s"], r["source"]])
    return buf.getvalue()


def _page(summary: dict, figures: dict[str, Path]) -> str:
    from verification.page import report
    recs = list(summary["truth"])
    truth_table = report._table(["receiver", "truth", "window", "stored uncertainty"],
                                [[r, v["kind"], v["source"], v.get("uncertainty")]
                                 for r, v in summary["truth"].items()]
                                + [[r, "none", why, None] for r, why in summary["absent"].items()])
    header = ["file", "spacing (mm)", "wall (s)"] + [f"rel-L2 {r}" for r in recs] + \
             [f"shift {r} (ns)" for r in recs] + [f"envelope / phase {r}" for r in recs]
    rows = []
    for r in summary["inputs"]:
        e = r["errors"]
        rows.append([r["label"], None if r["spacing"] is None else r["spacing"] * 1e3, r["wall_time_s"]]
                    + [f"{e[x]['rel_l2']:.3e}" for x in recs] + [e[x]["shift_s"] * 1e9 for x in recs]
                    + [f"{e[x]['envelope_misfit']:.2e} / {e[x]['phase_misfit']:.2e}" for x in recs])
    data = {"scene": summary["scene"], "truth": truth_table, "errors": report._table(header, rows),
            "orders": [f"{s}: " + ", ".join(f"{r} {o:.2f}" for r, o in v.items()) for s, v in summary["orders"].items()],
            "warnings": summary["warnings"], "generated": summary["generated"],
            "figures": {k: report._img(p) for k, p in figures.items()},
            "inputs": report._table(["file", "read from", "format", "frame"],
                                    [[r["label"], r["source"], r["format"], r["frame"]] for r in summary["inputs"]])}
    env = report.template_env()
    return report._render(lambda: env.get_template("compare.html.j2").render(report._tracked(data, "")),
                          "compare page")


def write_outputs(out_dir: Path, summary: dict, inputs: list[Input], tr: Truth) -> None:
    """Everything into a temporary folder beside out_dir, then swapped in: an interrupted or failed
    write leaves the previous output whole."""
    from verification.page import figures
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_dir.with_name(f"{out_dir.name}.part{os.getpid()}")
    old = out_dir.with_name(f"{out_dir.name}.old{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        (tmp / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        (tmp / "errors.csv").write_text(errors_csv(summary["inputs"]))
        figs = {"traces": figures.compare_figure(tr.traces, tr.windows, {i.label: i.run for i in inputs},
                                                 tmp / "traces.png", f"{tr.scene}: against the truth")}
        recs = list(tr.traces)
        first = "A" if "A" in recs else recs[0]
        pts = [{"method": r["series"], "rel_l2": r["errors"][first]["rel_l2"], "wall_time_s": r["wall_time_s"],
                "spacing": r["spacing"] or 0.0, "label": r["label"]} for r in summary["inputs"]
               if r["wall_time_s"] and r["errors"][first]["rel_l2"] > 0]
        if pts:
            figs["speed_error"] = figures.speed_error_figure(pts, tmp / "speed_error.png",
                                                             f"{tr.scene}: wall time against error",
                                                             xlabel=f"rel-L2 at {first} against the truth")
        (tmp / "index.html").write_text(_page(summary, figs))
        if out_dir.exists():
            out_dir.rename(old)
        tmp.rename(out_dir)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def add_arguments(p) -> None:
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="results to score: an HDF5 results file, a folder of <receiver>.csv (or a path with "
                        "{receiver} in it), a folder of SPECFEM2D seismograms (NET.STA.BX?.semd)")
    p.add_argument("--scene", required=True, help="the scene the results were made on: a name (steel_plate) or file")
    p.add_argument("--labels", default=None, help="comma-separated, one a file (default: the file's name)")
    p.add_argument("--spacings", default=None,
                   help="comma-separated spacings in m, one a file (an HDF5 results file says its own)")
    p.add_argument("--wall-times", default=None,
                   help="comma-separated wall times in s, one a file (an HDF5 results file says its own)")
    p.add_argument("--frame", default=None,
                   help="SPECFEM2D: which of its components is u1 and u3, with signs, e.g. u1=-BXX,u3=+BXZ "
                        "(default u1=+BXX,u3=-BXZ: its z points up, the suite's x3 into the plate)")
    p.add_argument("--time-shift", type=float, default=0.0,
                   help="seconds added to the times of CSV and SPECFEM2D files (SPECFEM2D starts its axis "
                        "before the source's t = 0)")
    p.add_argument("--station", action="append", default=[],
                   help="RECEIVER=STATION when a SPECFEM2D station's code is not the receiver's name (repeatable)")
    p.add_argument("--methods", default=None,
                   help="also run the suite's own solvers on the scene at its resolutions, e.g. mps,efit,fem")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--out", default=None, help="output folder (default compare/<scene>/)")


def main(args) -> int:
    from verification.runs.runner import ROOT
    try:
        scene_file, table = scene_table(args.scene)
        receivers = [r["name"] for r in table.get("receivers", [])]
        inputs = load_inputs(args.files, receivers, args)
        tr = truth(scene_file, table)
        if args.methods:
            inputs += suite_runs(scene_file, [m.strip() for m in args.methods.split(",") if m.strip()],
                                 args.threads, args.quiet)
        period = table.get("source", {}).get("period")
        rows, warnings = score(inputs, tr, float(period) if isinstance(period, (int, float)) else None)
    except (TruthError, readers.ReadError) as e:
        print(f"compare: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    recs = list(tr.traces)
    summary = {"scene": tr.scene, "scene_file": str(scene_file),
               "truth": {r: {"kind": tr.kinds[r], "source": tr.sources[r], "window_end_s": tr.windows[r]}
                         | ({"uncertainty": tr.uncertainty[r]} if r in tr.uncertainty else {}) for r in recs},
               "absent": tr.absent, "inputs": rows, "orders": orders(rows, recs), "warnings": warnings,
               "generated": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    out = Path(args.out) if args.out else ROOT / "compare" / tr.scene
    write_outputs(out, summary, inputs, tr)
    width = max(len(r["label"]) for r in rows)
    print(f"compare: {tr.scene}: " + "; ".join(f"{r} against the {tr.kinds[r]}" + (
        f" until {tr.windows[r] * 1e6:.2f} µs" if tr.kinds[r] == "exact" else "") for r in recs))
    for r, why in tr.absent.items():
        print(f"compare: {r} not scored: {why}")
    for r in rows:
        print(f"  {r['label']:<{width}}  " + "  ".join(
            f"{x} rel-L2 {r['errors'][x]['rel_l2']:.3e} shift {r['errors'][x]['shift_s'] * 1e9:+.2f} ns" for x in recs))
    for s, v in summary["orders"].items():
        print(f"  observed order, {s}: " + ", ".join(f"{r} {o:.2f}" for r, o in v.items()))
    for w in warnings:
        print(f"compare: warning: {w}", file=sys.stderr)
    print(f"compare: wrote {out}/ (summary.json, errors.csv, index.html)")
    return 0
