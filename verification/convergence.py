"""`./suite convergence --scene S --method M --spacings a,b,c`: each spacing run (cached), the error
at every receiver against the scene's reference, the wall time, and the observed order from a
least-squares fit of log error on log spacing; a table, a log-log plot and
results/convergence_S_M.json. `--variant OPTION=v1,v2` runs solver options side by side and writes
results/convergence_S_M_OPTION.json (.csv, .png) instead, so a variant study never overwrites the
default one. Each row also records `steps` (n_steps), for the cost per particle-step."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from verification.page import figures
from verification.runs import config, executors
from verification.analysis.metrics import compare, observed_order
from verification.truth.reference_build import ReferenceMissing, load
from verification.runs.runner import ROOT, RunSpec, results_dir, run, run_all


def resolve_scene(scene: str) -> tuple[str, str]:
    known = {**config.REPORT_SCENES, **config.CI_REPORT_SCENES}
    if scene in known:
        return scene, known[scene]
    p = Path(scene)
    if not (p if p.is_absolute() else ROOT / p).exists():
        raise SystemExit(f"convergence: --scene: no scene named or at '{scene}'")
    return config.scene_table(scene)["name"], scene


def parse_variants(items: list[str]) -> list[tuple[str, tuple[str, ...]]]:
    """[("rotation=polar", ("--rotation", "polar")), ...]; the empty variant when none given.
    Items naming different options combine as every combination of their values, in the order
    given: ["variant=drp,lsmps", "boundary=cell,face"] gives four series, e.g.
    ("variant=drp boundary=face", ("--variant", "drp", "--boundary", "face"))."""
    if not items:
        return [("default", ())]
    by_key: dict[str, list[str]] = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"convergence: --variant: expected OPTION=v1,v2, got '{item}'")
        key, values = item.split("=", 1)
        key = key.lstrip("-")
        vals = [v for v in values.split(",") if v]
        if not key or not vals:
            raise SystemExit(f"convergence: --variant: expected OPTION=v1,v2, got '{item}'")
        by_key.setdefault(key, []).extend(v for v in vals if v not in by_key.get(key, []))
    out: list[tuple[str, tuple[str, ...]]] = [("", ())]
    for key, vals in by_key.items():
        out = [((label + " " if label else "") + f"{key}={v}", extra + (f"--{key}", v)) for label, extra in out
               for v in vals]
    return out


def study(scene: str, method: str, spacings: list[float], variants, threads=None, quiet=False,
          executor=None) -> dict:
    name, scene_file = resolve_scene(scene)
    end = config.end_time(scene_file)
    # The stored reference (verification/references/<scene>.h5): a study never builds one.
    stored, stale = load(name, scene_file=scene_file)
    if stale:
        print(f"[convergence] {name}: the stored reference is stale ({'; '.join(stale)}); used as it is",
              file=sys.stderr)
    ref = stored.reference
    rows = []
    # Every run first (side by side on Slurm: verification/runner.run_all), then read from the cache.
    run_all([(RunSpec(method, scene_file, spacing=h, extra=extra),
              {"threads": threads, "show_progress": not quiet, "label": f"{label} h={h:g}"})
             for label, extra in variants for h in spacings], executor=executor)
    for label, extra in variants:
        for h in spacings:
            spec = RunSpec(method, scene_file, spacing=h, extra=extra)
            r = run(spec, threads=threads, show_progress=not quiet, label=f"{label} h={h:g}", executor=executor)
            row = {"series": label, "spacing": h, "wall_time_s": r.attrs["wall_time_s"],
                   "n_unknowns": r.attrs["n_unknowns"], "dt": r.attrs["dt"],
                   "steps": int(r.attrs["n_steps"]), "errors": {}}
            for rec, tr in ref.receivers.items():
                row["errors"][rec] = compare(r.receivers[rec], tr, end).as_dict()
            row["rel_l2"] = row["errors"]["A"]["rel_l2"]
            rows.append(row)
    orders = {}
    for label, _ in variants:
        pts = [r for r in rows if r["series"] == label]
        orders[label] = observed_order([p["spacing"] for p in pts], [p["rel_l2"] for p in pts]) \
            if len(pts) >= 2 else None
        for p in pts:
            p["order"] = orders[label]
    return {"scene": name, "method": method, "reference": {"method": ref.attrs.get("method", "fem"), "spacing": ref.attrs["spacing"],
                                                          "degree": ref.attrs.get("degree"),
                                                          "extrapolation": stored.extrapolations["reference"],
                                                          "file": str(stored.path), "stale": bool(stale),
                                                          "uncertainty": {r: u["rel_l2"] for r, u in
                                                                          stored.summary.get("uncertainty", {}).items()}},
            "rows": rows, "observed_order_A": orders}


def output_stem(scene_name: str, method: str, variant_items: list[str]) -> str:
    """convergence_S_M, or convergence_S_M_OPTION[_OPTION2...] for a --variant study."""
    stem = f"convergence_{scene_name}_{method}"
    options = []
    for item in variant_items:
        key = item.split("=", 1)[0].lstrip("-")
        if key not in options:
            options.append(key)
    return stem + "".join(f"_{k}" for k in options)


def main(args) -> int:
    spacings = [float(s) for s in args.spacings.split(",") if s]
    if not spacings or any(h <= 0 for h in spacings):
        raise SystemExit("convergence: --spacings: give positive spacings in m, e.g. 4e-4,2e-4")
    try:
        result = study(args.scene, args.method, spacings, parse_variants(args.variant), args.threads, args.quiet,
                       executors.make(getattr(args, "executor", None)))
    except ReferenceMissing as e:
        print(f"convergence: {e}", file=sys.stderr)
        return 2
    out = results_dir()
    out.mkdir(parents=True, exist_ok=True)
    stem = output_stem(result["scene"], args.method, args.variant)
    (out / f"{stem}.json").write_text(json.dumps(result, indent=1))
    lines = ["series,spacing_m,rel_l2_A,rel_l2_abs_A,peak_rel_A,shift_ns_A,wall_time_s,n_unknowns"]
    print(f"{'series':>16} {'spacing':>9} {'rel-L2 A':>9} {'peak':>8} {'shift ns':>9} {'wall s':>8}")
    for r in result["rows"]:
        e = r["errors"]["A"]
        lines.append(f"{r['series']},{r['spacing']:g},{e['rel_l2']:.6g},{e['rel_l2_abs']:.6g},"
                     f"{e['peak_rel']:.6g},{e['shift_s'] * 1e9:.4g},{r['wall_time_s']:.4g},{r['n_unknowns']}")
        print(f"{r['series']:>16} {r['spacing']:9.3g} {e['rel_l2']:9.4f} {e['peak_rel']:8.4f} "
              f"{e['shift_s'] * 1e9:9.3f} {r['wall_time_s']:8.2f}")
    (out / f"{stem}.csv").write_text("\n".join(lines) + "\n")
    for label, order in result["observed_order_A"].items():
        print(f"observed order at A ({label}): {order:.3f}" if order is not None else
              f"observed order at A ({label}): needs two spacings")
    first = next(iter(result["observed_order_A"].values()))
    figures.convergence_figure(result["rows"], first, out / f"{stem}.png",
                               f"{result['scene']}: {args.method} convergence at A")
    print(f"wrote {out / stem}.json, .csv, .png", file=sys.stderr)
    return 0
