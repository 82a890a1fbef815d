"""Run the solvers through their command lines, with a cache of results files.

Two kinds of cache entry (results/):
* scene runs (`cache/<scene>/`, cheap): keyed by the scene text, the settings (spacing, end time,
  courant, extra arguments) and a content hash of the solver's sources and common/, so a rerun
  with nothing changed only reads files and any edit recomputes;
* reference levels (`levels/<scene>/`, hours): keyed by the scene text, the settings and the
  solver's declared numerics version (`<solver> --describe`), so a refactor or a comment keeps
  them and only a change that moves results (and raises the version) recomputes. Each has a .json
  of its provenance: the command, the commit, the host, the date, the wall time.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import fcntl
import hashlib
import json
import os
import platform
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from verification.runs import integrity, methods
from verification.runs.methods import shown
from verification.runs.executors import LocalExecutor
from verification.analysis.results import RunResults, read_results

ROOT = Path(__file__).resolve().parents[2]
# The registered methods (methods.toml, or the file WAVE_METHODS names: verification/runs/methods.py).
METHODS = methods.registry().names


def build_dir() -> Path:
    b = Path(os.environ.get("WAVE_BUILD_DIR", "build"))
    return b if b.is_absolute() else ROOT / b


def results_dir() -> Path:
    r = Path(os.environ.get("WAVE_RESULTS_DIR", "results"))
    return r if r.is_absolute() else ROOT / r


class SolverFailed(RuntimeError):
    """A solver that did not give what was asked of it (a run, or its --describe): one line."""
    def __init__(self, spec: "RunSpec | None", code: int, message: str, what: str | None = None):
        super().__init__(f"{what or spec.describe()}: exit {code}: {message}")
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
        return methods.registry()[self.method].executable(build_dir())

    def command(self, output: Path, threads: int | None = None, quiet: bool = True) -> list[str]:
        """The run's command line from the method's registry entry (the suite's solver command line,
        contract §3, for the three built-in solvers), then its own options (`extra`)."""
        # Under MPI the ranks share the cores: threads per rank = threads / ranks.
        cmd = methods.registry()[self.method].argv(build_dir(), self.scene_path, output, spacing=self.spacing,
                                                   end=self.end, courant=self.courant,
                                                   threads=max(1, threads // self.ranks) if threads else None,
                                                   quiet=quiet)
        cmd += list(self.extra)
        if self.ranks > 1:
            # --quiet: without it mpirun follows a rank's non-zero exit (e.g. 4, a full disk) with a
            # banner of its own, and the solver's one line is no longer the last one.
            cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--quiet", "-np", str(self.ranks)] + cmd
        return cmd


_source_hashes: dict[str, str] = {}


def all_sources() -> list[str]:
    """Every registered method's sources (for the commit's '+dirty')."""
    return list(dict.fromkeys(s for m in methods.registry().methods.values() for s in m.sources))


def solver_version(method: str) -> str:
    """Content hash of the sources that make the solver (its registry entry's `sources`: for the
    built-in solvers its folder, common/, the build files; not the Markdown files in them). Content,
    not commit: a commit elsewhere (a README, the harness) keeps the cache valid, any change to the
    solver's code invalidates it. ./suite builds before the harness runs."""
    exe = methods.registry()[method].executable(build_dir())
    if not exe.exists():
        raise FileNotFoundError(f"{exe} is not built (./suite build)")
    if method not in _source_hashes:
        h = hashlib.sha256()
        for top in methods.registry()[method].sources:
            p = ROOT / top
            files = (sorted(f for f in p.rglob("*") if f.is_file() and f.suffix != ".md")
                     if p.is_dir() else [p])
            for f in files:
                h.update(str(f.relative_to(ROOT)).encode())
                h.update(f.read_bytes())
        _source_hashes[method] = h.hexdigest()[:16]
    return _source_hashes[method]


# Where each solver declares its numerics version (the constant the messages point to).
NUMERICS_VERSION_FILES = {name: m.numerics_version_file or f"its registry entry ({methods.registry().path.name})"
                          for name, m in methods.registry().methods.items()}
_descriptions: dict[str, dict] = {}


def describe(method: str) -> dict:
    """What the solver says of itself (`<solver> --describe`, JSON): its numerics version, its
    spacing key and default, and every choice a scene offers (e.g. choices["mps.variant"]). The
    harness asks instead of copying the solvers' names and defaults."""
    if method not in _descriptions:
        m = methods.registry()[method]
        if not m.describe:
            # A solver without --describe: its registry entry says it.
            _descriptions[method] = {"method": method, "numerics_version": m.numerics_version,
                                     "spacing_key": m.spacing_key, "default_spacing": m.default_spacing,
                                     "choices": {}}
            return _descriptions[method]
        exe = m.executable(build_dir())
        if not exe.exists():
            raise FileNotFoundError(f"{exe} is not built (./suite build)")
        proc = subprocess.run(m.describe_command(build_dir()), capture_output=True, text=True)
        try:
            d = json.loads(proc.stdout)
            for key in ("numerics_version", "spacing_key", "default_spacing", "choices"):
                d[key]  # noqa: B018 (each must be there)
        except (ValueError, KeyError, TypeError) as e:
            out = (proc.stdout.strip() or proc.stderr.strip()).splitlines()
            raise SolverFailed(None, proc.returncode, f"not the expected JSON ({type(e).__name__}: {e}"
                               f"{'; ' + out[-1] if out else ''})", what=f"{exe} --describe") from None
        _descriptions[method] = d
    return _descriptions[method]


def numerics_version(method: str) -> int:
    """The solver's declared numerics version, as its executable reports it (`--describe`)."""
    return int(describe(method)["numerics_version"])


def commit() -> str:
    """The repository's HEAD (short), '+dirty' when a solver's sources differ from it."""
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--",
                                *all_sources()], capture_output=True,
                               text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def scene_spacing(scene_path: Path, method: str) -> float:
    """The method's spacing in a scene file (the solver's default when the key is absent; the
    key and the default as the solver states them, `--describe`)."""
    d = describe(method)
    section, key = d["spacing_key"].split(".")
    table = tomllib.loads(Path(scene_path).read_text())
    return float(table.get(section, {}).get(key, d["default_spacing"]))


def cache_key(spec: RunSpec, keyed: str = "sources") -> str:
    """The entry's key: scene text, settings and either the solver's source hash (keyed="sources")
    or its numerics version (keyed="numerics")."""
    h = hashlib.sha256()
    h.update(spec.scene_path.read_bytes())
    settings = dataclasses.asdict(spec)
    settings.pop("scene")
    if settings["spacing"] is None:
        # The scene's own spacing, spelled out: a run "at the scene resolution" and the same run
        # asked for by spacing (e.g. by a convergence study) share one cache entry.
        settings["spacing"] = scene_spacing(spec.scene_path, spec.method)
    h.update(json.dumps(settings, sort_keys=True).encode())
    if keyed == "numerics":
        h.update(f"numerics_version={numerics_version(spec.method)}".encode())
    elif keyed == "sources":
        h.update(solver_version(spec.method).encode())
    else:
        raise ValueError(f"cache_key: keyed must be 'sources' or 'numerics', not {keyed!r}")
    return h.hexdigest()[:20]


def cache_path(spec: RunSpec, keyed: str = "sources") -> Path:
    folder = "levels" if keyed == "numerics" else "cache"
    return results_dir() / folder / spec.scene_name() / f"{spec.method}_{cache_key(spec, keyed)}.h5"


def relative_command(spec: RunSpec, output: str = "RESULT.h5", threads: int | None = None) -> str:
    """The solver's command line for `spec`, with paths relative to the repository (provenance)."""
    cmd = " ".join(spec.command(Path(output), threads=threads, quiet=True))
    return cmd.replace(str(ROOT) + "/", "")


def read_cached(spec: RunSpec, keyed: str = "sources") -> RunResults | None:
    """The cache's entry for `spec` when there is one it can trust (checksum; see _trusted_entry),
    else None (a damaged entry is set aside and named in a warning line)."""
    out = cache_path(spec, keyed)
    return _trusted_entry(out, spec, None) if out.exists() else None


def run_all(jobs: list[tuple[RunSpec, dict]], executor=None) -> None:
    """Puts every job's results in the cache: each (spec, keyword arguments of run()). An executor
    that runs jobs side by side (SlurmExecutor.concurrent: one Slurm job each, submitted together and
    waited for together) gets them all at once, each in a thread of its own that waits for its job;
    the local executor runs them one after another, as run() would. If any fails, the others still
    finish (each lands in the cache whole or not at all) and the first failure is raised."""
    if not getattr(executor, "concurrent", False) or len(jobs) < 2:
        for spec, kw in jobs:
            run(spec, executor=executor, **kw)
        return
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=min(len(jobs), executor.max_jobs)) as pool:
        futures = [pool.submit(run, spec, executor=executor, **kw) for spec, kw in jobs]
        errors = [f.exception() for f in futures]
    first = next((e for e in errors if e is not None), None)
    if first is not None:
        raise first


def run(spec: RunSpec, *, threads: int | None = None, show_progress: bool = True,
        label: str = "", keyed: str = "sources", executor=None) -> RunResults:
    """The results of `spec`: from the cache (keyed by the solver's sources, or for reference
    levels by its numerics version), else by running the solver. Each computed entry gets a .json:
    its settings and its provenance."""
    out = cache_path(spec, keyed)
    if (cached := _cached_entry(out, spec, threads)) is not None:
        return cached
    out.parent.mkdir(parents=True, exist_ok=True)
    with entry_lock(out) as lock_fd:
        # another process may have computed it while this one waited for the lock
        if (cached := _cached_entry(out, spec, threads)) is not None:
            return cached
        _remove_stale_temporaries(out)
        prefix = f"{label} " if label else ""
        print(f"[harness] {prefix}running {spec.describe()}", file=sys.stderr, flush=True)
        started = datetime.datetime.now(datetime.timezone.utc)
        t0 = time.monotonic()
        # The executor (verification/runs/executors.py: this machine, or a Slurm job) puts a whole
        # results file at `out` or says why not; what follows is the same for both.
        returncode, message = (executor or LocalExecutor(keep_fds=(lock_fd,))).execute(spec, out, threads,
                                                                                       show_progress)
        if returncode != 0:
            raise SolverFailed(spec, returncode, message)
        # The checksum of the bytes the solver wrote, taken before they are read and trusted.
        digest = integrity.sha256_of(out)
        try:
            result = read_results(out)
        except (OSError, KeyError, ValueError) as e:
            integrity.set_aside(out)
            raise SolverFailed(spec, returncode,
                               f"wrote an unreadable results file ({integrity.one_line(e)})") from None
        integrity.record(out, digest)
        _write_meta(out, spec, result, threads, started, time.monotonic() - t0)
        return result


def _write_meta(out: Path, spec: RunSpec, result: RunResults, threads: int | None,
                started: datetime.datetime, harness_wall_s: float | None, note: str | None = None) -> None:
    """The entry's .json: its settings and provenance (written atomically: the report lists the
    cache's runs by these files)."""
    meta = dataclasses.asdict(spec) | {
        "harness_wall_s": harness_wall_s,
        "provenance": {"command": relative_command(spec, out.name, threads), "commit": commit(),
                       "host": platform.node(), "cpus": os.cpu_count(),
                       "date": started.strftime("%Y-%m-%d %H:%M UTC"),
                       "wall_time_s": float(result.attrs["wall_time_s"]),
                       "numerics_version": result.attrs.get("numerics_version"),
                       "version": result.attrs.get("version")} | ({"note": note} if note else {})}
    meta_path = out.with_suffix(".json")
    tmp = meta_path.with_name(f"{meta_path.name}.part{os.getpid()}")
    try:
        tmp.write_text(json.dumps(meta, indent=1))
        tmp.replace(meta_path)
    finally:
        tmp.unlink(missing_ok=True)


def _cached_entry(out: Path, spec: RunSpec, threads: int | None) -> RunResults | None:
    """The entry's results if it is in the cache and trusted (_trusted_entry), else None."""
    return _trusted_entry(out, spec, threads) if out.exists() else None


def _trusted_entry(out: Path, spec: RunSpec, threads: int | None, then: str = "recomputing it") -> RunResults | None:
    """A cache entry's results when its checksum matches (or, for an entry without one, when it
    reads in full: its checksum is then recorded). A damaged entry is set aside (renamed, kept for a
    look), named in one warning line, and None returned: the caller recomputes it."""
    c = integrity.check(out)
    why = c.detail
    result = None
    if c.ok:
        try:
            result = read_results(out)
        except (OSError, KeyError, ValueError) as e:
            why = f"unreadable ({type(e).__name__}: {integrity.one_line(e)})"
    elif c.status == "unrecorded":
        result, why = integrity.adopt(out, read_results)
    if result is not None:
        if not out.with_suffix(".json").exists():
            # The harness stopped between the solver's rename and the .json: write it now, so the
            # entry is listed among the cached runs exactly as if the run had finished normally.
            mtime = datetime.datetime.fromtimestamp(out.stat().st_mtime, datetime.timezone.utc)
            _write_meta(out, spec, result, threads, mtime, None,
                        note="recorded when the entry was next read (the harness had stopped before)")
        return result
    try:
        aside = integrity.set_aside(out)
        where = f"set aside as {aside.name}"
    except OSError as e:
        where = f"could not be set aside ({integrity.one_line(e)})"
        out.unlink(missing_ok=True)
    print(f"[harness] warning: cache entry {shown(out)}: {why}; {where}; {then}", file=sys.stderr, flush=True)
    return None


def _remove_stale_temporaries(out: Path) -> None:
    """A solver killed while it wrote (SIGKILL: no handler runs) leaves `<out>.tmp<pid>` (and the
    .xdmf's) behind; remove those whose process is gone before the entry is computed again."""
    for tmp in [*out.parent.glob(out.name + ".tmp*"), *out.parent.glob(out.with_suffix(".xdmf").name + ".tmp*")]:
        pid = tmp.name.rsplit(".tmp", 1)[-1]
        if not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
            continue  # still running (another harness computing the same entry)
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def entry_lock(out: Path):
    """An exclusive lock (flock) on `<entry>.lock` while this process computes the entry; yields its
    file descriptor, which the local executor hands on to the solver, so that the lock outlives a
    harness killed while its solver runs, until that solver ends. Another process that wants the
    same entry waits for it, then reads the entry rather than run the same spec beside it: two
    solvers renaming onto one entry would leave the later's bytes under the earlier's recorded
    checksum (a results file carries its wall time, so two runs of one spec differ in bytes)."""
    fd = os.open(out.with_name(out.name + ".lock"), os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"[harness] waiting for another process, which is computing {shown(out)}",
                  file=sys.stderr, flush=True)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield fd
    finally:
        os.close(fd)  # releases the lock (the solver's copy of it has ended with the solver)


def cached_runs(scene_name: str) -> list[tuple[RunSpec, RunResults]]:
    """Every run the cache holds for a scene (scene runs and reference levels) whose numerics
    version is the solver's current one (for the speed-against-error plot and time_to_error):
    entries of other versions, or made before results carried one, stay on disk but are left out,
    as are MPS runs made before the shared time loop (their wall time meant less)."""
    found = []
    for folder in ("cache", "levels"):
        for meta in sorted((results_dir() / folder / scene_name).glob("*.json")):
            h5 = meta.with_suffix(".h5")
            if not h5.exists():
                continue
            try:
                d = json.loads(meta.read_text())
                d.pop("harness_wall_s", None)
                d.pop("provenance", None)
                d["extra"] = tuple(d.get("extra", ()))
                spec = RunSpec(**d)
            except (OSError, ValueError, TypeError) as e:
                print(f"[harness] left out of the cached runs: {h5}: {e}", file=sys.stderr)
                continue
            r = _trusted_entry(h5, spec, None, then="left out of the cached runs")
            if r is None:
                continue
            if r.attrs.get("numerics_version") != numerics_version(spec.method):
                continue
            if spec.method == "mps" and "stepping_time_s" not in r.attrs:
                # Before the shared time loop the MPS's wall_time_s left its set-up out (EFIT's and
                # the FEM's counted it, as all three do now): not comparable in time-to-error.
                print(f"[harness] left out of the cached runs: {h5}: made before the shared time loop, "
                      "its wall_time_s leaves the set-up out", file=sys.stderr)
                continue
            found.append((spec, r))
    return found
