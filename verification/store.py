"""The reference store: the report's reference and cross-check level runs, kept in the repository.

`results/` is a local cache: on a new machine it is empty, and the report's finest levels cost
hours on two cores (CFRP: EFIT 0.00625 mm 90 min; a finer FEM level more than a session). The
store keeps those runs under verification/reference_runs/<scene>/ with the file name the cache
gives them, `<method>_<cache key>.h5`. The key hashes the scene text, the run settings and the
solver's sources (runner.cache_key), so a stored file is taken only for exactly the run the solver
would make from the same sources; a changed solver, scene or setting has another key and the store
is passed over. The files are the solver's own results files, recompressed (gzip + shuffle: the
same values bit for bit, about a third of the size), each with a <key>.json of its provenance:
the command, the solver version, the commit, the host, the date and the wall time.

runner.run takes a stored file when the cache lacks it and copies it into the cache (the report
lists those runs as stored and says where they came from). WAVE_NO_STORE=1, or
`./suite report --no-store`, recomputes everything. `./suite store` puts the report's current level
runs from the cache into the store; `--prune` removes entries that no current level run has.
"""
from __future__ import annotations

import dataclasses
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

import h5py

from verification.runner import ROOT, RunSpec, cache_key, cache_path, solver_version


def store_dir() -> Path:
    d = Path(os.environ.get("WAVE_STORE_DIR", ROOT / "verification" / "reference_runs"))
    return d if d.is_absolute() else ROOT / d


def enabled() -> bool:
    return os.environ.get("WAVE_NO_STORE", "") not in ("1", "true", "yes")


def stored_path(spec: RunSpec) -> Path:
    return store_dir() / spec.scene_name() / f"{spec.method}_{cache_key(spec)}.h5"


def _copy_compressed(src: Path, dst: Path) -> None:
    """src's groups, datasets and attributes into dst, every dataset gzip-compressed (lossless)."""
    with h5py.File(src, "r") as a, h5py.File(dst, "w") as b:
        for k, v in a.attrs.items():
            b.attrs[k] = v

        def copy(name, obj):
            if isinstance(obj, h5py.Group):
                g = b.require_group(name)
                for k, v in obj.attrs.items():
                    g.attrs[k] = v
            else:
                data = obj[()]
                kw = {"compression": "gzip", "compression_opts": 9, "shuffle": True} if obj.shape else {}
                d = b.create_dataset(name, data=data, **kw)
                for k, v in obj.attrs.items():
                    d.attrs[k] = v
        a.visititems(copy)


def fetch(spec: RunSpec, out: Path) -> dict | None:
    """Copy the stored run of `spec` to the cache path `out` (with its .json and .xdmf); returns its
    provenance, or None when the store has no such run or is switched off."""
    if not enabled():
        return None
    src = stored_path(spec)
    if not src.exists():
        return None
    meta = json.loads(src.with_suffix(".json").read_text())
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    shutil.copyfile(src, tmp)
    tmp.replace(out)  # never a half-copied file under the cache name
    if src.with_suffix(".xdmf").exists():
        shutil.copyfile(src.with_suffix(".xdmf"), out.with_suffix(".xdmf"))
    provenance = meta["provenance"]
    out.with_suffix(".json").write_text(json.dumps(meta["spec"] | {"harness_wall_s": meta.get("harness_wall_s"),
                                                                   "from_store": provenance}, indent=1))
    print(f"[harness] from the reference store: {spec.describe()} (computed {provenance['date']} on "
          f"{provenance['host']}, {provenance['wall_time_s']:.0f} s)", file=sys.stderr, flush=True)
    return provenance


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def put(spec: RunSpec) -> Path | None:
    """The cached run of `spec` into the store (None if the cache does not have it)."""
    src = cache_path(spec)
    if not src.exists():
        return None
    dst = stored_path(spec)
    if dst.exists() and dst.with_suffix(".json").exists():
        # Stored already, under the same key (the same scene, settings and sources): keep that
        # entry and its provenance (the commit and date it was made at). To replace it (a quieter
        # wall time), remove it first.
        return dst
    dst.parent.mkdir(parents=True, exist_ok=True)
    meta_path = src.with_suffix(".json")
    cached_meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    with h5py.File(src, "r") as f:
        wall = float(f.attrs["wall_time_s"])
    tmp = dst.with_name(dst.name + ".part")
    _copy_compressed(src, tmp)
    tmp.replace(dst)
    if src.with_suffix(".xdmf").exists():
        shutil.copyfile(src.with_suffix(".xdmf"), dst.with_suffix(".xdmf"))
    date = datetime.datetime.fromtimestamp(src.stat().st_mtime, datetime.timezone.utc)
    command = " ".join(spec.command(Path(src.name), quiet=True))
    meta = {"spec": dataclasses.asdict(spec) | {"extra": list(spec.extra)},  # as runner.run writes it
            "harness_wall_s": cached_meta.get("harness_wall_s"),
            "provenance": {"date": date.strftime("%Y-%m-%d %H:%M UTC"), "host": platform.node(),
                           "commit": _commit(), "solver_version": solver_version(spec.method),
                           "cpus": os.cpu_count(), "wall_time_s": wall,
                           "command": command.replace(str(ROOT) + "/", "")}}
    dst.with_suffix(".json").write_text(json.dumps(meta, indent=1))
    return dst


def report_level_specs(scenes: dict[str, str]) -> list[RunSpec]:
    from verification import config
    return [s for f in scenes.values() for m in ("fem", "efit") for s in config.level_specs(f, m)]


def main(args) -> int:
    from verification import config
    scenes = {k: v for k, v in config.REPORT_SCENES.items() if not args.scenes or k in args.scenes}
    if args.scenes and len(scenes) != len(set(args.scenes)):
        print(f"store: --scene: unknown scene (known: {', '.join(config.REPORT_SCENES)})", file=sys.stderr)
        return 2
    specs = report_level_specs(scenes)
    missing = 0
    for spec in specs:
        dst = put(spec)
        if dst is None:
            missing += 1
            print(f"[store] not in the cache (run ./suite report first): {spec.describe()}", file=sys.stderr)
        else:
            print(f"[store] {spec.describe()}: {dst.relative_to(ROOT)} ({dst.stat().st_size / 1e6:.1f} MB)",
                  file=sys.stderr)
    if args.prune:
        keep = {stored_path(s) for s in report_level_specs(config.REPORT_SCENES)}
        for f in sorted(store_dir().glob("*/*.h5")):
            if f not in keep:
                for g in (f, f.with_suffix(".json"), f.with_suffix(".xdmf")):
                    g.unlink(missing_ok=True)
                print(f"[store] pruned {f.relative_to(ROOT)}", file=sys.stderr)
    return 1 if missing else 0
