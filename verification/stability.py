"""`./suite stability [--quick]`: the three solvers on the hard cases of scenes/hard/ (strong
anisotropy, near-fluid, corners, long runs, jittered and wide MPS stencils).

For each case and method:

* **Predicted limit**: dt_limit = 2/omega_max, from the results file (each solver's power
  iteration or Lanczos on its discrete operator). The solvers run at courant x stable_dt with
  stable_dt = safety x dt_limit (safety 0.99 in all three).
* **Observed limit**: bisection over x = dt/dt_limit with `--force`, a fixed number of steps
  (STEPS) and the solvers' own blow-up detector (exit 3: non-finite, or energy past 10x the
  pulse's peak). Each trial sets --end = STEPS x dt so that every trial runs exactly STEPS steps.
  The run at courant 1 (x = safety) is always one of the trials: if it blows up, the method's
  prediction is UNSAFE on that case, which is a failure whatever the 2 % agreement says.
  Pass: |observed/predicted - 1| <= 2 % (cross-method/analytic tier, 1e-2) and courant 1 finite.
* **At the scene's courant (0.5)**: every receiver trace and the energy stay finite; the energy
  E = kinetic + strain over the last half of the run (after the pulse, the patch clamped: E is
  conserved) is fitted with a line, drift = slope x window / mean E must stay below +1e-2
  (1e-2 tier: a growth trend of 1 % over the window fails; decay is reported, not failed);
  for the snapshots of CFRP and near-fluid, the grid-scale share of |u|^2 (2-D FFT, Hann
  window, radial |k| above half the snapshot grid's Nyquist wavenumber) is measured and reported
  for MPS and, as the baseline, for EFIT and FEM. It is a measurement, not a pass/fail. The
  scenes' snapshot grid is 0.75 l0: on a grid of l0 every point lies midway between particles,
  where bilinear sampling cancels a particle-scale mode exactly and the measure could not see it.

Why STEPS = 2000 (see `steps_to_blow_up`): at dt = (1 + d) dt_limit the top mode of a
central-difference / leap-frog / symplectic-Euler step has |lambda| with
lambda^2 - (2 - w^2 dt^2) lambda + 1 = 0, w dt = 2 (1 + d). For d = 0.5 % that is |lambda| = 1.22
per step, so a mode seeded at round-off (1e-16 of the signal) needs ~190 steps to reach the
detector's sqrt(10) x signal. STEPS = 2000 is ten times that (the seed may be smaller than
round-off for a mode the source barely touches); the smallest excess it can still resolve is
d ~ 5e-5 (`smallest_resolved_excess`), far below the 2 % tolerance and the 1e-3 bisection resolution.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import html
import json
import math
import re
import sys
import time
import tomllib

import numpy as np

from verification.analysis.results import RunResults
from verification.runs.runner import ROOT, RunSpec, SolverFailed, describe, results_dir, run

STEPS = 2000                 # steps of every bisection trial (module docstring)
LONG_STEPS = 100_000         # the long run
AGREEMENT_TOL = 0.02         # |observed/predicted - 1|, cross-method/analytic tier
BISECTION_REL = 1e-3         # bracket width at which the bisection stops
DRIFT_TOL = 1e-2             # energy growth over the last half of the run, 1e-2 tier
BLOWUP_EXIT = 3
ROUNDOFF = 1e-16             # relative seed of a mode no source excites
DETECTOR_AMPLITUDE = math.sqrt(10.0)  # energy 10x peak = amplitude sqrt(10) x signal


@dataclasses.dataclass(frozen=True)
class Case:
    name: str
    scene: str
    methods: tuple[str, ...] = ("mps", "efit", "fem")
    quick: bool = False          # in --quick (CI)
    slow: bool = False           # the long run: full mode only
    long_run: bool = False       # stable run of exactly LONG_STEPS steps
    grid_share: bool = False     # measure the snapshot's grid-scale share
    extra: tuple[str, ...] = ()  # solver arguments of every run of the case (e.g. an MPS variant)


def mps_variants() -> tuple[str, ...]:
    """The MPS variants beside the seed, as mps_solver names them (`--describe`)."""
    return tuple(v for v in describe("mps")["choices"]["mps.variant"] if v != "seed")


# The MPS variants (mps/README.md "Variants") on the hard cases their stencil path
# supports: not the jittered sets (list path), not re 3.1 / 4.0 for drp (its own fixed stencil).
# Each variant also on the face-aligned lattice (mps.boundary = face: "_face" cases), and drp also
# with its axis moduli ("_axis" cases: mps.stabilisation = axis, mps/README.md "Axis moduli").
def _variant_cases():
    out = []
    for v in mps_variants():
        for moduli in ("", "_axis") if v == "drp" else ("",):
            for lattice in ("", "_face"):
                x = (("--variant", v) + (("--boundary", "face") if lattice else ())
                     + (("--stabilisation", "axis") if moduli else ()))
                n = v + lattice + moduli
                out += [Case(f"cfrp_{n}", "scenes/hard/cfrp.toml", methods=("mps",), quick=True, grid_share=True,
                             extra=x),
                        Case(f"zinc_{n}", "scenes/hard/zinc.toml", methods=("mps",), quick=True, extra=x),
                        Case(f"near_fluid_{n}", "scenes/hard/near_fluid.toml", methods=("mps",), quick=True,
                             grid_share=True, extra=x),
                        Case(f"corners_{n}", "scenes/hard/corners.toml", methods=("mps",), extra=x),
                        Case(f"long_run_{n}", "scenes/hard/long_run.toml", methods=("mps",), slow=True, long_run=True,
                             extra=x)]
                if v != "drp":
                    out += [Case(f"mps_re31_{n}", "scenes/hard/mps_re31.toml", methods=("mps",), extra=x),
                            Case(f"mps_re40_{n}", "scenes/hard/mps_re40.toml", methods=("mps",), extra=x)]
    return tuple(out)


_BASE_CASES = (
    Case("cfrp", "scenes/hard/cfrp.toml", quick=True, grid_share=True),
    Case("zinc", "scenes/hard/zinc.toml", quick=True),
    Case("near_fluid", "scenes/hard/near_fluid.toml", quick=True, grid_share=True),
    Case("mps_jitter05", "scenes/hard/mps_jitter05.toml", methods=("mps",)),
    Case("mps_jitter20", "scenes/hard/mps_jitter20.toml", methods=("mps",), quick=True),
    Case("mps_re31", "scenes/hard/mps_re31.toml", methods=("mps",)),
    Case("mps_re40", "scenes/hard/mps_re40.toml", methods=("mps",)),
    Case("corners", "scenes/hard/corners.toml"),
    Case("long_run", "scenes/hard/long_run.toml", slow=True, long_run=True),
)


@functools.cache
def cases() -> tuple[Case, ...]:
    """Every case: the three solvers' and each MPS variant's (asked of the built mps_solver)."""
    return _BASE_CASES + _variant_cases()


def growth_per_step(excess: float) -> float:
    """|lambda| of the top mode of a two-step (leap-frog-type) scheme at dt = (1+excess) dt_limit."""
    b = 2.0 - 4.0 * (1.0 + excess) ** 2
    return abs((b - math.sqrt(b * b - 4.0)) / 2.0) if b * b > 4.0 else 1.0


def steps_to_blow_up(excess: float) -> int:
    """Steps for a mode seeded at round-off to reach the blow-up detector at that excess."""
    return math.ceil(math.log(DETECTOR_AMPLITUDE / ROUNDOFF) / math.log(growth_per_step(excess)))


def smallest_resolved_excess(steps: int) -> float:
    """The smallest excess over the limit that still blows up from round-off within `steps`."""
    lo, hi = 1e-12, 1.0
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if steps_to_blow_up(mid) <= steps else (mid, hi)
    return hi


# ------------------------------------------------------------------ measurements

def predicted_limit(attrs: dict) -> tuple[float, float]:
    """(stable_dt_limit = 2/omega_max, stable_dt_safety) from a results file's standard
    attributes (common/standard_attributes.tsv: the same names in all three solvers)."""
    missing = [k for k in ("stable_dt_limit", "stable_dt_safety") if k not in attrs]
    if missing:
        raise KeyError(f"{attrs.get('method')}: results file lacks the standard attributes {missing}")
    limit, safety = attrs["stable_dt_limit"], attrs["stable_dt_safety"]
    if not math.isclose(attrs["stable_dt"], safety * limit, rel_tol=1e-9):
        raise ValueError(f"{attrs.get('method')}: stable_dt {attrs['stable_dt']} != safety x limit")
    return float(limit), float(safety)


def energy_drift(r: RunResults, pulse_end: float) -> dict:
    """Linear fit of E = kinetic + strain over the last half of the run (after the pulse)."""
    if r.energy is None:
        raise ValueError(f"{r.path.name}: no /energy (the hard scenes ask for it)")
    t, e = r.energy["t"], r.energy["kinetic"] + r.energy["strain"]
    t_end = float(t[-1])
    start = max(0.5 * t_end, pulse_end)
    m = t >= start
    if m.sum() < 10:
        raise ValueError(f"{r.path.name}: only {m.sum()} energy samples after the pulse")
    slope, _ = np.polyfit(t[m], e[m], 1)
    mean = float(np.mean(e[m]))
    return {"drift": float(slope * (t[m][-1] - t[m][0]) / mean),
            "oscillation": float((e[m].max() - e[m].min()) / mean),
            "window_s": [float(t[m][0]), float(t[m][-1])], "samples": int(m.sum()),
            "finite": bool(np.all(np.isfinite(e)))}


def grid_scale_share(u1: np.ndarray, u3: np.ndarray, spacing: float) -> float:
    """Share of |u|^2 at radial wavenumbers above half the grid's Nyquist wavenumber pi/spacing.
    A 2-D Hann window first: the snapshot is not periodic, and the jump at its edges would
    otherwise leak into every wavenumber."""
    n3, n1 = u1.shape
    w = np.outer(np.hanning(n3), np.hanning(n1))
    k1 = 2 * np.pi * np.fft.fftfreq(n1, spacing)
    k3 = 2 * np.pi * np.fft.fftfreq(n3, spacing)
    kk = np.hypot(*np.meshgrid(k1, k3))
    p = np.abs(np.fft.fft2(u1 * w)) ** 2 + np.abs(np.fft.fft2(u3 * w)) ** 2
    total = p.sum()
    return float(p[kk > 0.5 * np.pi / spacing].sum() / total) if total > 0 else float("nan")


@dataclasses.dataclass
class Bisection:
    lo: float                    # largest x = dt/dt_limit that stayed finite for STEPS steps
    hi: float                    # smallest x that blew up
    trials: list[dict]
    courant_one_finite: bool

    @property
    def observed(self) -> float:
        return 0.5 * (self.lo + self.hi)


def bisect_limit(case: Case, method: str, limit: float, safety: float, scene: str,
                 threads: int, steps: int = STEPS) -> Bisection:
    """Bisection over x = dt/dt_limit; every trial runs exactly `steps` steps with --force."""
    trials: list[dict] = []

    def finite(x: float) -> bool:
        courant = x / safety
        # end just below steps x dt: the solver takes n = ceil(end/dt) = steps steps, dt = end/steps.
        end = steps * courant * safety * limit * (1 - 1e-7)
        spec = RunSpec(method, scene, end=end, courant=courant, extra=case.extra + ("--force",))
        try:
            r = run(spec, threads=threads, show_progress=False)
        except SolverFailed as e:
            if e.code != BLOWUP_EXIT:
                raise
            trials.append({"x": x, "courant": courant, "finite": False, "message": str(e).split(": ", 2)[-1]})
            return False
        if r.attrs["n_steps"] != steps:
            raise RuntimeError(f"{spec.describe()}: ran {r.attrs['n_steps']} steps, not {steps}")
        trials.append({"x": r.attrs["dt"] / limit, "courant": courant, "finite": True})
        return True

    one = finite(safety)                       # courant 1: the step the solver calls safe
    lo, hi = (safety, None) if one else (None, safety)
    if hi is None:
        x = 1 + AGREEMENT_TOL
        while hi is None:
            if finite(x):
                lo, x = x, x * 1.05
                if x > 2.0:
                    hi = float("inf")      # no blow-up up to twice the prediction: reported
            else:
                hi = x
    if lo is None:
        x = 1 - AGREEMENT_TOL
        while lo is None:
            if finite(x):
                lo = x
            else:
                hi, x = x, x * 0.95
                if x < 0.2:
                    lo = 0.0
    while math.isfinite(hi) and hi - lo > BISECTION_REL * lo and lo > 0:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if finite(mid) else (lo, mid)
    return Bisection(lo, hi, trials, one)


def stable_run(case: Case, method: str, threads: int) -> RunResults:
    if not case.long_run:
        return run(RunSpec(method, case.scene, extra=case.extra), threads=threads, show_progress=False)
    # Exactly LONG_STEPS steps at the scene's courant: read dt_max from a short probe first.
    courant = tomllib.loads((ROOT / case.scene).read_text())["time"]["courant"]
    probe = run(RunSpec(method, case.scene, end=2e-6, extra=case.extra), threads=threads, show_progress=False)
    end = LONG_STEPS * courant * probe.attrs["stable_dt"] * (1 - 1e-7)
    r = run(RunSpec(method, case.scene, end=end, extra=case.extra), threads=threads, show_progress=False)
    if r.attrs["n_steps"] != LONG_STEPS:
        raise RuntimeError(f"{case.name}/{method}: ran {r.attrs['n_steps']} steps, not {LONG_STEPS}")
    return r


def bisection_scene(case: Case) -> str:
    """The case's scene without snapshots (a snapshot time past a short trial's end is refused)
    and without the energy record; everything else -- and so the operator and its limit -- equal."""
    text = (ROOT / case.scene).read_text()
    text = re.sub(r"(?m)^times\s*=.*$", "times = []", text)
    text = re.sub(r"(?m)^energy\s*=\s*true", "energy = false", text)
    folder = results_dir() / "stability" / "scenes"
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{case.name}_bisection.toml"
    if not p.exists() or p.read_text() != text:
        p.write_text(text)
    return str(p)


def limit_failures(b: Bisection, safety: float, steps: int) -> list[str]:
    out = []
    if not b.courant_one_finite:
        out.append(f"UNSAFE: courant 1 (dt = {safety:.3g} x predicted) blew up within {steps} steps; "
                   f"observed limit {b.observed:.4f} x predicted")
    if abs(b.observed - 1) > AGREEMENT_TOL:
        out.append(f"observed/predicted = {b.observed:.4f}, outside 1 +- {AGREEMENT_TOL}")
    return out


def evaluate_one(case: Case, method: str, threads: int = 1, steps: int = STEPS) -> dict:
    t0 = time.monotonic()
    row: dict = {"case": case.name, "method": method, "scene": case.scene}
    try:
        r = stable_run(case, method, threads)
    except SolverFailed as e:
        # Still measure the limit: the prediction from a short run, then the bisection.
        probe = run(RunSpec(method, case.scene, end=1e-6, extra=case.extra), threads=threads, show_progress=False)
        limit, safety = predicted_limit(probe.attrs)
        b = bisect_limit(case, method, limit, safety, bisection_scene(case), threads, steps)
        row.update(predicted_s=limit, stable_dt_s=float(probe.attrs["stable_dt"]), safety=safety,
                   observed_lo=b.lo * limit, observed_hi=b.hi * limit, observed_s=b.observed * limit,
                   ratio=b.observed, courant_one_finite=b.courant_one_finite, trials=b.trials,
                   ok=False, failures=[f"run at the scene's courant failed: {e}"]
                   + limit_failures(b, safety, steps),
                   wall_s=time.monotonic() - t0)
        return row
    limit, safety = predicted_limit(r.attrs)
    pulse_end = float(tomllib.loads(r.attrs["scene_toml"])["source"]["period"])
    finite = all(np.all(np.isfinite(tr.u1)) and np.all(np.isfinite(tr.u3)) for tr in r.receivers.values())
    drift = energy_drift(r, pulse_end)
    row.update(predicted_s=limit, stable_dt_s=float(r.attrs["stable_dt"]), safety=safety,
               courant=float(r.attrs["courant"]), n_steps=int(r.attrs["n_steps"]),
               dt_s=float(r.attrs["dt"]), finite=bool(finite and drift["finite"]),
               energy_drift=drift["drift"], energy_oscillation=drift["oscillation"],
               energy_window_s=drift["window_s"],
               receiver_peaks={k: float(np.max(tr.magnitude)) for k, tr in r.receivers.items()})
    if case.grid_share and r.snapshots:
        spacing = float(r.snapshot_x1[1] - r.snapshot_x1[0])
        row["grid_share"] = {f"{s.t:.3g}": grid_scale_share(s.u1, s.u3, spacing) for s in r.snapshots}
        row["grid_share_spacing_m"] = spacing
    b = bisect_limit(case, method, limit, safety, bisection_scene(case), threads, steps)
    row.update(observed_lo=b.lo * limit, observed_hi=b.hi * limit, observed_s=b.observed * limit,
               ratio=b.observed, courant_one_finite=b.courant_one_finite, trials=b.trials)
    failures = limit_failures(b, safety, steps)
    if not row["finite"]:
        failures.append("non-finite values at courant 0.5")
    if drift["drift"] > DRIFT_TOL:
        failures.append(f"energy grows by {drift['drift']:.3g} over the last half (tolerance {DRIFT_TOL})")
    row.update(ok=not failures, failures=failures, wall_s=time.monotonic() - t0)
    return row


def selected_cases(quick: bool, only: list[str] | None = None) -> list[Case]:
    every = cases()
    chosen = [c for c in every if (c.quick if quick else True)]
    if only:
        unknown = set(only) - {c.name for c in every}
        if unknown:
            raise SystemExit(f"stability: --case: unknown {sorted(unknown)}; known: {[c.name for c in every]}")
        chosen = [c for c in every if c.name in only]
    return chosen


def evaluate(quick: bool, only: list[str] | None = None, jobs: int = 2, threads: int = 1,
             steps: int = STEPS, log=None) -> list[dict]:
    """Every (case, method) of the mode, `jobs` at a time (each solver run on `threads` threads)."""
    pairs = [(c, m) for c in selected_cases(quick, only) for m in c.methods]
    rows: dict[int, dict] = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(evaluate_one, c, m, threads, steps): i for i, (c, m) in enumerate(pairs)}
        for f in concurrent.futures.as_completed(futures):
            i = futures[f]
            rows[i] = f.result()
            if log:
                log(line(rows[i]))
    return [rows[i] for i in range(len(pairs))]


# ------------------------------------------------------------------ output

def _g(x, spec=".4g"):
    return "–" if x is None else format(x, spec)


def share_text(row: dict) -> str:
    s = row.get("grid_share")
    return ", ".join(f"{v:.3g} @{t}s" for t, v in s.items()) if s else "–"


HEADER = ["case", "method", "predicted 2/ω (ns)", "observed (ns)", "obs/pred", "courant 1 finite",
          "finite @0.5", "energy drift", "grid-scale share", "wall (s)", "verdict"]


def table_rows(rows: list[dict]) -> list[list[str]]:
    out = []
    for r in rows:
        if "predicted_s" not in r:
            out.append([r["case"], r["method"]] + ["–"] * 8 + ["FAIL: " + "; ".join(r["failures"])])
            continue
        if "finite" not in r:          # the run at the scene's courant blew up; the limit is measured
            obs = f"{r['observed_s'] * 1e9:.5g} [{r['observed_lo'] * 1e9:.5g}, {r['observed_hi'] * 1e9:.5g}]"
            out.append([r["case"], r["method"], f"{r['predicted_s'] * 1e9:.5g}", obs, f"{r['ratio']:.4f}",
                        "yes" if r["courant_one_finite"] else "NO", "NO", "–", "–", f"{r['wall_s']:.0f}",
                        "FAIL: " + "; ".join(r["failures"])])
            continue
        obs = f"{r['observed_s'] * 1e9:.5g} [{r['observed_lo'] * 1e9:.5g}, {r['observed_hi'] * 1e9:.5g}]"
        out.append([r["case"], r["method"], f"{r['predicted_s'] * 1e9:.5g}", obs, f"{r['ratio']:.4f}",
                    "yes" if r["courant_one_finite"] else "NO", "yes" if r["finite"] else "NO",
                    f"{r['energy_drift']:+.2e}", share_text(r), f"{r['wall_s']:.0f}",
                    "ok" if r["ok"] else "FAIL: " + "; ".join(r["failures"])])
    return out


def line(r: dict) -> str:
    return " | ".join(table_rows([r])[0])


def markdown(rows: list[dict], meta: dict) -> str:
    t = table_rows(rows)
    out = [f"# Stability on hard cases ({meta['mode']} mode)", "",
           f"Bisection trials run {meta['steps']} steps each (a mode 0.5 % above the limit grows "
           f"{meta['growth_0p5pct']:.3f}x per step and reaches the detector from round-off in "
           f"{meta['steps_needed_0p5pct']} steps; the smallest excess {meta['steps']} steps resolve is "
           f"{meta['smallest_excess']:.1e}). Pass: |obs/pred - 1| <= {AGREEMENT_TOL}, courant 1 finite, "
           f"energy drift over the last half <= {DRIFT_TOL}. Grid-scale share: |u|^2 above half the "
           "snapshot grid's Nyquist wavenumber (Hann window, radial |k|).", "",
           "| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    out += ["| " + " | ".join(c.replace("|", "/") for c in row) + " |" for row in t]
    out += ["", f"Total wall time {meta['wall_s']:.0f} s; {meta['failed']} of {len(rows)} failed."]
    return "\n".join(out) + "\n"


def html_fragment(rows: list[dict], meta: dict) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in HEADER)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                   for row in table_rows(rows))
    return (f"<p>{meta['mode']} mode, {meta['steps']} steps per bisection trial; pass: "
            f"|observed/predicted − 1| ≤ {AGREEMENT_TOL}, courant 1 finite, energy drift ≤ {DRIFT_TOL}. "
            f"{meta['failed']} of {len(rows)} failed.</p><table><tr>{head}</tr>{body}</table>")


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="the CI subset (under ~4 min on 2 cores)")
    parser.add_argument("--case", dest="cases", action="append", help="only this case (repeatable)")
    parser.add_argument("--jobs", type=int, default=2, help="solver runs at a time (default 2)")
    parser.add_argument("--threads", type=int, default=1, help="threads per solver run (default 1)")
    parser.add_argument("--steps", type=int, default=STEPS,
                        help=f"steps per bisection trial (default {STEPS}; a diagnostic knob)")


def main(args) -> int:
    t0 = time.monotonic()
    quick = bool(getattr(args, "quick", False))
    steps = int(getattr(args, "steps", STEPS))
    custom = bool(getattr(args, "cases", None)) or steps != STEPS
    print(" | ".join(HEADER), flush=True)
    rows = evaluate(quick, getattr(args, "cases", None), getattr(args, "jobs", 2),
                    getattr(args, "threads", 1), steps, log=lambda s: print(s, flush=True))
    meta = {"mode": ("quick" if quick else "full") + (" (custom)" if custom else ""), "steps": steps, "long_steps": LONG_STEPS,
            "growth_0p5pct": growth_per_step(0.005), "steps_needed_0p5pct": steps_to_blow_up(0.005),
            "smallest_excess": smallest_resolved_excess(steps), "agreement_tol": AGREEMENT_TOL,
            "drift_tol": DRIFT_TOL, "bisection_rel": BISECTION_REL, "wall_s": time.monotonic() - t0,
            "failed": sum(not r["ok"] for r in rows)}
    # A subset (--case) or another step count must not overwrite the table of a whole mode.
    suffix = ("_quick" if quick else "") + ("_custom" if custom else "")
    res = results_dir()
    res.mkdir(parents=True, exist_ok=True)
    (res / f"stability{suffix}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    (res / f"stability{suffix}.md").write_text(markdown(rows, meta))
    report = ROOT / "report"
    report.mkdir(exist_ok=True)
    (report / f"stability{suffix}.html").write_text(html_fragment(rows, meta))
    print("\n" + markdown(rows, meta))
    print(f"[stability] wrote {res / f'stability{suffix}.json'}, .md and report/stability{suffix}.html "
          f"in {meta['wall_s']:.0f} s", file=sys.stderr)
    for r in rows:
        for f in r["failures"]:
            print(f"[stability] FAIL {r['case']}/{r['method']}: {f}", file=sys.stderr)
    return 0 if meta["failed"] == 0 else 1


if __name__ == "__main__":
    import argparse
    p = argparse.ArgumentParser(prog="stability")
    add_arguments(p)
    sys.exit(main(p.parse_args()))
