"""Run the solvers through their command lines, with a cache of results files.

A run is keyed by the scene text, the settings (spacing, end time, courant, extra arguments) and
the solver's version -- a content hash of the solver's sources and common/ -- so a rerun with
nothing changed only reads files.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from verification.results import RunResults, read_results

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("mps", "efit", "fem")


def build_dir() -> Path:
    b = Path(os.environ.get("WAVE_BUILD_DIR", "build"))
    return b if b.is_absolute() else ROOT / b


def results_dir() -> Path:
    r = Path(os.environ.get("WAVE_RESULTS_DIR", "results"))
    return r if r.is_absolute() else ROOT / r


class SolverFailed(RuntimeError):
    def __init__(self, spec: "RunSpec", code: int, message: str):
        super().__init__(f"{spec.describe()}: exit {code}: {message}")
        self.code = code


@dataclasses.dataclass(frozen=True)
class RunSpec:
    method: str
    scene: str                      # path relative to the repository (or absolute)
    spacing: float | None = None    # None: the scene's own
    end: float | None = None
    courant: float | None = None
    extra: tuple[str, ...] = ()     # solver-specific arguments, e.g. ("--degree", "4")
    ranks: int = 1                  # MPI ranks (FEM only)

    @property
    def scene_path(self) -> Path:
        p = Path(self.scene)
        return p if p.is_absolute() else ROOT / p

    def scene_name(self) -> str:
        return tomllib.loads(self.scene_path.read_text())["name"]

    def describe(self) -> str:
        parts = [self.method, self.scene_path.stem]
        if self.spacing is not None:
            parts.append(f"h={self.spacing:g}")
        if self.end is not None:
            parts.append(f"end={self.end:g}")
        if self.courant is not None:
            parts.append(f"courant={self.courant:g}")
        parts += list(self.extra)
        if self.ranks > 1:
            parts.append(f"ranks={self.ranks}")
        return " ".join(parts)

    def executable(self) -> Path:
        return build_dir() / "bin" / f"{self.method}_solver"

    def command(self, output: Path, threads: int | None = None, quiet: bool = True) -> list[str]:
        cmd = [str(self.executable()), str(self.scene_path), "-o", str(output)]
        if self.spacing is not None:
            cmd += ["--spacing", repr(self.spacing)]
        if self.end is not None:
            cmd += ["--end", repr(self.end)]
        if self.courant is not None:
            cmd += ["--courant", repr(self.courant)]
        if threads:
            # Under MPI the ranks share the cores: threads per rank = threads / ranks.
            cmd += ["--threads", str(max(1, threads // self.ranks))]
        if quiet:
            cmd.append("--quiet")
        cmd += list(self.extra)
        if self.ranks > 1:
            cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(self.ranks)] + cmd
        return cmd


SOLVER_SOURCES = {"mps": "mps", "efit": "efit_reference", "fem": "fem_reference"}
SHARED_SOURCES = ("common", "cmake", "CMakeLists.txt")
_source_hashes: dict[str, str] = {}


def solver_version(method: str) -> str:
    """Content hash of the sources that make the solver (its folder, common/, the build files;
    not the Markdown files in them). Content, not commit: a commit elsewhere (a README, the
    harness) keeps the cache valid, any change to the solver's code invalidates it. ./suite
    builds before the harness runs."""
    exe = build_dir() / "bin" / f"{method}_solver"
    if not exe.exists():
        raise FileNotFoundError(f"{exe} is not built (./suite build)")
    if method not in _source_hashes:
        h = hashlib.sha256()
        for top in (SOLVER_SOURCES[method], *SHARED_SOURCES):
            p = ROOT / top
            files = (sorted(f for f in p.rglob("*") if f.is_file() and f.suffix != ".md")
                     if p.is_dir() else [p])
            for f in files:
                h.update(str(f.relative_to(ROOT)).encode())
                h.update(f.read_bytes())
        _source_hashes[method] = h.hexdigest()[:16]
    return _source_hashes[method]


SPACING_KEYS = {"mps": ("spacing", 0.1e-3), "efit": ("spacing", 0.05e-3), "fem": ("cell_size", 0.5e-3)}


def scene_spacing(scene_path: Path, method: str) -> float:
    """The method's spacing in a scene file (its documented default when the key is absent)."""
    key, default = SPACING_KEYS[method]
    table = tomllib.loads(Path(scene_path).read_text())
    return float(table.get(method, {}).get(key, default))


def cache_key(spec: RunSpec) -> str:
    h = hashlib.sha256()
    h.update(spec.scene_path.read_bytes())
    settings = dataclasses.asdict(spec)
    settings.pop("scene")
    if settings["spacing"] is None:
        # The scene's own spacing, spelled out: a run "at the scene resolution" and the same run
        # asked for by spacing (e.g. by a convergence study) share one cache entry.
        settings["spacing"] = scene_spacing(spec.scene_path, spec.method)
    h.update(json.dumps(settings, sort_keys=True).encode())
    h.update(solver_version(spec.method).encode())
    return h.hexdigest()[:20]


def cache_path(spec: RunSpec) -> Path:
    return results_dir() / "cache" / spec.scene_name() / f"{spec.method}_{cache_key(spec)}.h5"


def run(spec: RunSpec, *, threads: int | None = None, show_progress: bool = True,
        label: str = "") -> RunResults:
    """The results of `spec`: from the cache, else from the reference store (verification/store.py),
    else by running the solver."""
    out = cache_path(spec)
    if out.exists():
        return read_results(out)
    from verification import store  # (store imports this module)
    if store.fetch(spec, out) is not None:
        return read_results(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    prefix = f"{label} " if label else ""
    print(f"[harness] {prefix}running {spec.describe()}", file=sys.stderr, flush=True)
    t0 = time.monotonic()
    proc = subprocess.run(spec.command(out, threads=threads, quiet=not show_progress),
                          stdout=subprocess.DEVNULL, stderr=None if show_progress else subprocess.PIPE,
                          text=True)
    if proc.returncode != 0:
        msg = (proc.stderr or "").strip().splitlines()
        raise SolverFailed(spec, proc.returncode, msg[-1] if msg else "see the output above")
    meta = dataclasses.asdict(spec) | {"harness_wall_s": time.monotonic() - t0}
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1))
    return read_results(out)


def cached_runs(scene_name: str) -> list[tuple[RunSpec, RunResults]]:
    """Every run the cache holds for a scene made by the current solver sources (for the
    speed-against-error plot): entries of older versions stay on disk but are left out."""
    folder = results_dir() / "cache" / scene_name
    found = []
    for meta in sorted(folder.glob("*.json")):
        h5 = meta.with_suffix(".h5")
        if not h5.exists():
            continue
        d = json.loads(meta.read_text())
        d.pop("harness_wall_s", None)
        d.pop("from_store", None)  # provenance of a run the reference store supplied
        d["extra"] = tuple(d.get("extra", ()))
        try:
            spec = RunSpec(**d)
            if cache_path(spec) != h5:
                continue  # made by other solver sources
            found.append((spec, read_results(h5)))
        except Exception:  # a stale or foreign file: the plot simply leaves it out
            continue
    return found
