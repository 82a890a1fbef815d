"""`./suite regress`: the coarse CI scenes through every solver, against baselines stored in the
repository (regression tier: rel-L2 <= 1e-3 per receiver) and against each other (cross-method
tier: first arrivals at A within 1e-2 relative). `--update` rewrites the baselines and says what
moved."""
from __future__ import annotations

import dataclasses
import datetime
import sys
from pathlib import Path

import h5py
import numpy as np

from verification import config
from verification.metrics import compare, first_arrival
from verification.results import RunResults, Trace
from verification.runner import METHODS, ROOT, RunSpec, build_dir, run

BASELINE_DIR = ROOT / "verification" / "baselines"
REGRESSION_TOL = 1e-3
ARRIVAL_TOL = 1e-2


@dataclasses.dataclass
class Check:
    name: str
    value: float
    tolerance: float

    @property
    def ok(self) -> bool:
        return bool(self.value <= self.tolerance)

    def line(self) -> str:
        return f"{'ok  ' if self.ok else 'FAIL'} {self.name}: {self.value:.3e} (tolerance {self.tolerance:.0e})"


def built_methods() -> list[str]:
    return [m for m in METHODS if (build_dir() / "bin" / f"{m}_solver").exists()]


def baseline_path(scene: str, method: str) -> Path:
    return BASELINE_DIR / f"{scene}_{method}.h5"


def read_baseline(path: Path) -> dict[str, Trace]:
    with h5py.File(path) as f:
        return {n: Trace(g["t"][()], g["u1"][()], g["u3"][()]) for n, g in f["receivers"].items()}


def write_baseline(path: Path, r: RunResults, spec: RunSpec) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["command"] = " ".join(spec.command(Path("RESULT.h5")))
        f.attrs["version"] = r.attrs["version"]
        f.attrs["date"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        for k in ("method", "spacing", "dt", "n_steps", "courant"):
            f.attrs[k] = r.attrs[k]
        for name, tr in r.receivers.items():
            g = f.create_group(f"receivers/{name}")
            for d in ("t", "u1", "u3"):
                g.create_dataset(d, data=getattr(tr, d))
    tmp.replace(path)


def regression_checks(scene: str, scene_file: str, method: str, r: RunResults) -> list[Check]:
    path = baseline_path(scene, method)
    if not path.exists():
        return [Check(f"{scene}/{method}: no baseline at {path.relative_to(ROOT)} "
                      "(./suite regress --update writes it)", np.inf, REGRESSION_TOL)]
    base = read_baseline(path)
    end = config.end_time(scene_file)
    checks = []
    for name, tr in base.items():
        if name not in r.receivers:
            checks.append(Check(f"{scene}/{method}/{name}: receiver missing", np.inf, REGRESSION_TOL))
            continue
        e = compare(r.receivers[name], tr, end)
        checks.append(Check(f"{scene}/{method}/{name} rel-L2 vs baseline", e.rel_l2, REGRESSION_TOL))
    return checks


def cross_method_checks(scene: str, runs: dict[str, RunResults]) -> list[Check]:
    """First arrival (1 % of peak |u|) at A: every method against the others."""
    arrivals = {m: first_arrival(r.receivers["A"].t, r.receivers["A"].magnitude) for m, r in runs.items()}
    checks = []
    methods = sorted(arrivals)
    for i, a in enumerate(methods):
        for b in methods[i + 1:]:
            rel = abs(arrivals[a] - arrivals[b]) / arrivals[b]
            checks.append(Check(f"{scene}: first arrival at A, {a} vs {b} "
                                f"({arrivals[a] * 1e6:.3f} vs {arrivals[b] * 1e6:.3f} us)", rel, ARRIVAL_TOL))
    return checks


def run_regression(methods: list[str] | None = None, update: bool = False,
                   threads: int | None = None) -> list[Check]:
    methods = methods or built_methods()
    checks: list[Check] = []
    for scene, scene_file in config.REGRESSION_SCENES.items():
        runs = {}
        for m in methods:
            spec = RunSpec(m, scene_file)
            r = run(spec, threads=threads, show_progress=False, label="regress")
            runs[m] = r
            if update:
                path = baseline_path(scene, m)
                moved = regression_checks(scene, scene_file, m, r) if path.exists() else []
                write_baseline(path, r, spec)
                for c in moved:
                    print(f"[regress] {c.name} moved by {c.value:.3e}", file=sys.stderr)
                print(f"[regress] wrote {path.relative_to(ROOT)}", file=sys.stderr)
            checks += regression_checks(scene, scene_file, m, r)
        if len(runs) > 1:
            checks += cross_method_checks(scene, runs)
    return checks


def main(args) -> int:
    methods = built_methods()
    missing = [m for m in METHODS if m not in methods]
    if missing:
        print(f"[regress] not built, not checked: {', '.join(missing)}", file=sys.stderr)
    checks = run_regression(methods, update=args.update, threads=args.threads)
    for c in checks:
        print(c.line())
    failed = [c for c in checks if not c.ok]
    print(f"regress: {len(checks) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0
