"""Which problem a method solves: the homogeneity check (issue "which problem each method solves").

Every scene the suite verifies is linear elastodynamics (formulation.md §1), so a method that solves
it gives histories proportional to the source's amplitude. The check runs the same run at the
scene's amplitude and at FACTOR (1/100) of it, divides the second by FACTOR, and reports the largest
rel-L2 of the (u1, u3) history over the receivers: the method's non-linearity at this amplitude.
A linear method gives round-off (~1e-15); the MPS's geometrically exact green_lagrange kinematics
gave 1.7e-2 at A on steel_plate (the reason the check exists). Above FAIL_ABOVE the report marks it.

The scaled run is the same RunSpec on a copy of the scene with `source.amplitude` multiplied and
`name` suffixed (results/scenes/), so it has a cache entry of its own and never joins the scene's
own runs (the speed-against-error plot, the variants table). Both runs share the time axis (the same
spacing, end and courant give the same dt), so no resampling enters the residual.

    python3 -m verification homogeneity --scene steel_plate_ci --method mps [--spacing H] [--end T]
        [--factor 0.01] [-- SOLVER OPTIONS...]
"""
from __future__ import annotations

import dataclasses
import json
import math
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

from verification.analysis.results import RunResults
from verification.runs.runner import ROOT, RunSpec, results_dir, run

FACTOR = 0.01
FAIL_ABOVE = 1e-6


class HomogeneityError(ValueError):
    """Bad input to the check (a zero or non-finite amplitude or factor, a scene it cannot scale):
    one line."""


def _check_number(x: float, what: str) -> float:
    if not isinstance(x, (int, float)) or isinstance(x, bool) or not math.isfinite(x) or x == 0.0:
        raise HomogeneityError(f"{what}: must be a finite number other than zero, not {x!r}")
    return float(x)


def scaled_scene(scene_path: Path, factor: float = FACTOR) -> Path:
    """A copy of the scene with source.amplitude times `factor` and name + "_amplitude_<factor>"
    (results/scenes/), the rest of the text unchanged; checked by reading it back."""
    factor = _check_number(factor, "homogeneity factor")
    text = Path(scene_path).read_text()
    table = tomllib.loads(text)
    try:
        amplitude = table["source"]["amplitude"]
        name = table["name"]
    except KeyError as e:
        raise HomogeneityError(f"{scene_path}: {e.args[0]}: missing (the check scales source.amplitude)") from None
    amplitude = _check_number(amplitude, f"{scene_path}: source.amplitude")
    scaled_name = f"{name}_amplitude_{factor:g}"
    out_text, n_amp = _replace_in_section(text, "source", "amplitude", repr(amplitude * factor))
    out_text, n_name = _replace_in_section(out_text, None, "name", json.dumps(scaled_name))
    back = tomllib.loads(out_text) if n_amp == n_name == 1 else None
    if back is None or back["source"]["amplitude"] != amplitude * factor or back["name"] != scaled_name:
        raise HomogeneityError(f"{scene_path}: source.amplitude and name must each be written once as "
                               "'key = value' lines for the check to scale them")
    folder = results_dir() / "scenes"
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"{Path(scene_path).stem}_amplitude_{factor:g}.toml"
    if not out.exists() or out.read_text() != out_text:
        tmp = out.with_name(out.name + ".part")
        tmp.write_text(out_text)
        tmp.replace(out)
    return out


def _replace_in_section(text: str, section: str | None, key: str, value: str) -> tuple[str, int]:
    """`key = ...` replaced by `key = value` in the top level (section None) or in [section]."""
    lines = text.splitlines(keepends=True)
    current = None
    count = 0
    pattern = re.compile(rf"^(\s*{re.escape(key)}\s*=\s*)([^#\n]*?)(\s*(#.*)?)$")
    for i, line in enumerate(lines):
        header = re.match(r"^\s*\[+\s*([^\]]+?)\s*\]+", line)
        if header:
            current = header.group(1)
            continue
        if current == section:
            m = pattern.match(line.rstrip("\n"))
            if m:
                lines[i] = m.group(1) + value + m.group(3) + ("\n" if line.endswith("\n") else "")
                count += 1
    return "".join(lines), count


def scaled_spec(spec: RunSpec, factor: float = FACTOR) -> RunSpec:
    return dataclasses.replace(spec, scene=str(scaled_scene(spec.scene_path, factor)))


def residual(full: RunResults, scaled: RunResults, factor: float = FACTOR) -> dict:
    """{"max": largest rel-L2 over the receivers, "receivers": {R: rel-L2}, "factor": factor} of
    `full` against `scaled` / factor, each receiver's (u1, u3) history on their common samples."""
    out = {}
    for name, a in full.receivers.items():
        b = scaled.receivers.get(name)
        if b is None:
            raise HomogeneityError(f"receiver {name}: missing from the scaled run")
        if a.t.shape != b.t.shape or not np.array_equal(a.t, b.t):
            raise HomogeneityError(f"receiver {name}: the two runs' time axes differ (not the same dt and end)")
        va = np.concatenate([a.u1, a.u3])
        vb = np.concatenate([b.u1, b.u3]) / factor
        norm = float(np.linalg.norm(va))
        out[name] = float(np.linalg.norm(va - vb) / norm) if norm > 0.0 else float("nan")
    finite = [x for x in out.values() if math.isfinite(x)]
    return {"max": max(finite) if finite else float("nan"), "receivers": out, "factor": factor,
            "fail_above": FAIL_ABOVE, "passed": bool(finite) and max(finite) <= FAIL_ABOVE}


def check(spec: RunSpec, full: RunResults | None = None, runner=None, factor: float = FACTOR, **run_kw) -> dict:
    """The homogeneity residual of `spec` (its results `full` when the caller has them): the scaled
    run from the cache or computed by `runner(spec)` (default runner.run)."""
    runner = runner or (lambda s: run(s, **run_kw))
    if full is None:
        full = runner(spec)
    return residual(full, runner(scaled_spec(spec, factor)), factor)


def verdict(h: dict | None) -> str:
    """One cell: the residual and a failing mark above FAIL_ABOVE."""
    if h is None:
        return "not run"
    x = h["max"]
    return f"{x:.1e}" + ("" if h["passed"] else f" FAIL (> {FAIL_ABOVE:g}: not linear at this amplitude)")


def add_arguments(p) -> None:
    p.add_argument("--scene", required=True, help="scene name (steel_plate_ci) or file")
    p.add_argument("--method", required=True, help="mps, efit or fem")
    p.add_argument("--spacing", type=float, default=None)
    p.add_argument("--end", type=float, default=None)
    p.add_argument("--factor", type=float, default=FACTOR, help="the scaled run's amplitude factor (default 0.01)")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("solver_options", nargs="*", help="after --: options passed to the solver (e.g. --variant drp)")


def main(args) -> int:
    scene = Path(args.scene)
    if not scene.suffix:
        scene = ROOT / "scenes" / f"{args.scene}.toml"
    if not scene.exists():
        print(f"suite homogeneity: error: --scene: {args.scene}: no such scene", file=sys.stderr)
        return 2
    try:
        _check_number(args.factor, "--factor")
        from verification.runs import config
        ranks = config.ranks(args.method)
        spec = RunSpec(args.method, str(scene), spacing=args.spacing, end=args.end,
                       extra=tuple(args.solver_options), ranks=ranks)
        h = check(spec, factor=args.factor, threads=args.threads)
    except HomogeneityError as e:
        print(f"suite homogeneity: error: {e}", file=sys.stderr)
        return 2
    for name, x in h["receivers"].items():
        print(f"{spec.describe()}: receiver {name}: rel-L2(full, scaled / {h['factor']:g}) = {x:.3e}")
    print(f"{spec.describe()}: non-linearity at this amplitude {verdict(h)}")
    return 0 if h["passed"] else 1
