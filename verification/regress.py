"""`./suite regress`: the coarse CI scenes through every solver, against baselines stored in the
repository (regression tier, tiers.REGRESSION = 1e-10: rel-L2 per receiver, sample by sample on the
baseline's own time axis; the solvers are deterministic) and against each other (cross-method
tier: EFIT against FEM on a smooth-source block, rel-L2 <= 1e-2; the MPS's error there must fall
with its spacing).

The check guards the numerics versions (runner.numerics_version): a run whose version equals its
baseline's must match it at the regression tier, so a change that moves results and does not raise
the version fails here; a raised version fails until `--update` writes new baselines. `--update`
refuses to rewrite a baseline that moved under an unchanged version (raise the version first, or
`--force` for a change of the CI scene itself) and says what moved."""
from __future__ import annotations

import dataclasses
import datetime
import sys
from pathlib import Path

import h5py
import numpy as np

from verification.analysis import tiers
from verification.runs import config
from verification.analysis.metrics import compare, observed_order, same_axis_rel_l2
from verification.analysis.results import RunResults, Trace
from verification.runs.runner import METHODS, NUMERICS_VERSION_FILES, ROOT, RunSpec, build_dir, run

BASELINE_DIR = ROOT / "verification" / "baselines"
REGRESSION_TOL = tiers.REGRESSION
CROSS_TOL = tiers.CROSS_METHOD
MPS_MIN_ORDER = 0.8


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
    return [m for m in METHODS if RunSpec(m, "").executable().exists()]


def baseline_path(scene: str, method: str) -> Path:
    return BASELINE_DIR / f"{scene}_{method}.h5"


def read_baseline(path: Path) -> tuple[dict[str, Trace], int | None]:
    """The baseline's traces and the numerics version it was made with (None: made before
    results carried one)."""
    with h5py.File(path) as f:
        version = f.attrs.get("numerics_version")
        return ({n: Trace(g["t"][()], g["u1"][()], g["u3"][()]) for n, g in f["receivers"].items()},
                None if version is None else int(version))


def write_baseline(path: Path, r: RunResults, spec: RunSpec) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with h5py.File(tmp, "w") as f:
        # Paths relative to the repository: the provenance must not name this machine's folders.
        cmd = [str(Path(c).relative_to(ROOT)) if c.startswith(str(ROOT)) else c
               for c in spec.command(Path("RESULT.h5"))]
        f.attrs["command"] = " ".join(cmd)
        f.attrs["version"] = r.attrs["version"]
        f.attrs["date"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        for k in ("method", "spacing", "dt", "n_steps", "courant", "numerics_version"):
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
    base, version = read_baseline(path)
    now = r.attrs.get("numerics_version")
    solver = r.attrs["method"]
    if version is None or now != version:
        why = ("has no numerics version" if version is None else
               f"was made with numerics version {version}, the solver now declares {now}")
        return [Check(f"{scene}/{method}: the baseline {why} (./suite regress --update writes new baselines)",
                      np.inf, REGRESSION_TOL)]
    checks = []
    for name, tr in base.items():
        if name not in r.receivers:
            checks.append(Check(f"{scene}/{method}/{name}: receiver missing", np.inf, REGRESSION_TOL))
            continue
        d = same_axis_rel_l2(r.receivers[name], tr)
        hint = "" if d <= REGRESSION_TOL else (
            f" (numerics version {now} unchanged: if the change is meant to move results, raise "
            f"numerics_version in {NUMERICS_VERSION_FILES.get(solver, solver)}; inf: the time axis differs)")
        checks.append(Check(f"{scene}/{method}/{name} rel-L2 vs baseline{hint}", d, REGRESSION_TOL))
    return checks


def update_baseline(scene: str, scene_file: str, label: str, r: RunResults, spec: RunSpec,
                    force: bool = False) -> list[Check]:
    """Rewrite a baseline from run `r` and say what moved; refused (the failing checks returned,
    the file kept) when it moved beyond the regression tier under an unchanged numerics version."""
    path = baseline_path(scene, label)
    same_version = path.exists() and read_baseline(path)[1] == r.attrs.get("numerics_version")
    moved = regression_checks(scene, scene_file, label, r) if same_version else []
    if any(not c.ok for c in moved) and not force:
        for c in moved:
            print(f"[regress] refused: {c.line()}", file=sys.stderr)
        print(f"[regress] {path.relative_to(ROOT)} kept: it moved beyond the regression tier under an "
              f"unchanged numerics version (raise it in {NUMERICS_VERSION_FILES.get(r.attrs['method'], r.attrs['method'])}, or --force "
              "when the CI scene itself changed)", file=sys.stderr)
        return [c for c in moved if not c.ok]
    write_baseline(path, r, spec)
    for c in moved:
        print(f"[regress] {c.name} moved by {c.value:.3e}", file=sys.stderr)
    print(f"[regress] wrote {path.relative_to(ROOT)}", file=sys.stderr)
    return []


def cross_method_checks(threads: int | None = None) -> list[Check]:
    """On the smooth-source block: EFIT against FEM at every receiver (cross-method tier), and
    the MPS at two spacings against FEM: its error must fall, at an observed order of at least
    MPS_MIN_ORDER (the seed's source row sits l0/2 below the face, an O(l0) offset, so first
    order is the floor expected; formulation.md §2 expects second order in the interior)."""
    scene = config.CROSS_METHOD_SCENE
    end = config.end_time(scene)
    fem = run(RunSpec("fem", scene), threads=threads, show_progress=False, label="cross-method")
    efit = run(RunSpec("efit", scene), threads=threads, show_progress=False, label="cross-method")
    checks = []
    for name, tr in fem.receivers.items():
        e = compare(efit.receivers[name], tr, end)
        checks.append(Check(f"block_ricker_ci/{name}: EFIT vs FEM rel-L2", e.rel_l2, CROSS_TOL))
    h = config.scene_spacing(scene, "mps")
    errs = []
    for spacing in (2 * h, h):
        m = run(RunSpec("mps", scene, spacing=spacing), threads=threads, show_progress=False,
                label="cross-method")
        errs.append(compare(m.receivers["A"], fem.receivers["A"], end).rel_l2)
    order = observed_order([2 * h, h], errs)
    checks.append(Check(f"block_ricker_ci/A: MPS rel-L2 vs FEM at l0 = {2 * h:g}, {h:g}: "
                        f"{errs[0]:.4f}, {errs[1]:.4f}; observed order {order:.2f} "
                        f"(value: {MPS_MIN_ORDER} - order, must be <= 0)", MPS_MIN_ORDER - order, 0.0))
    return checks


def run_regression(methods: list[str] | None = None, update: bool = False,
                   threads: int | None = None, force: bool = False) -> list[Check]:
    methods = methods or built_methods()
    checks: list[Check] = []
    # Each method at the scene's settings, plus the variants the baselines also hold (the best
    # MPS variant, drp), each under its own label.
    runs = [(m, m, ()) for m in methods]
    runs += [(label, m, extra) for label, (m, extra) in config.REGRESSION_VARIANTS.items() if m in methods]
    for scene, scene_file in config.REGRESSION_SCENES.items():
        for label, m, extra in runs:
            spec = RunSpec(m, scene_file, extra=extra)
            r = run(spec, threads=threads, show_progress=False, label="regress")
            if update:
                refused = update_baseline(scene, scene_file, label, r, spec, force)
                if refused:
                    checks += refused
                    continue
            checks += regression_checks(scene, scene_file, label, r)
    if not update and {"efit", "fem", "mps"} <= set(methods):
        checks += cross_method_checks(threads)
    return checks


def main(args) -> int:
    methods = built_methods()
    missing = [m for m in METHODS if m not in methods]
    if missing:
        print(f"[regress] not built, not checked: {', '.join(missing)}", file=sys.stderr)
    checks = run_regression(methods, update=args.update, threads=args.threads, force=args.force)
    for c in checks:
        print(c.line())
    failed = [c for c in checks if not c.ok]
    print(f"regress: {len(checks) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0
