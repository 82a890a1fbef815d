"""A scene's stored reference: one HDF5 file, verification/references/<scene>.h5, built by
`./suite reference build` (verification/truth/reference_build.py) and read by the report and the
convergence studies, which never compute reference levels themselves.

Layout (h5py and h5dump read it; each run group has the results layout of the contract §4):

    /                  attrs: format, scene, scene_toml, end_time_s, built (date, commit, host as
                       JSON), numerics_versions (JSON: {"fem": n, "efit": n}, the versions every
                       level was computed with), summary (JSON: the uncertainty figures and the
                       diagnostics computed when it was built)
    /reference         the FEM levels' Richardson extrapolation: receivers/<R>/{t,u1,u3} and the
                       finest level's snapshots (/snapshots/x1, x3, <k>/{u1,u3}); attrs: the
                       finest run's, plus extrapolation (JSON)
    /crosscheck        the same for EFIT
    /levels/<kind>/<i> every level run (kind reference | crosscheck, i = 0 the coarsest):
                       receivers/<R>/{t,u1,u3}, its results attributes, attrs spec and
                       provenance (JSON: command, commit, host, cpus, date, wall time)

Each group's receivers share one time dataset per group (HDF5 hard links), and every array is
gzip-compressed with shuffle: lossless, the values are the solvers' own bit for bit.
"""
from __future__ import annotations

import dataclasses
import json
import os
import sys
from pathlib import Path

import h5py
import numpy as np

from verification.runs import integrity
from verification.runs.methods import registry
from verification.analysis.results import RunResults, Snapshot, Trace, _attr
from verification.runs.methods import shown
from verification.runs.runner import ROOT, RunSpec

FORMAT = "wave-reference/1"
# kind -> method: the registry's policy (methods.toml: fem, efit)
KINDS = {"reference": registry().reference, "crosscheck": registry().crosscheck}
_COMPRESS = {"compression": "gzip", "compression_opts": 9, "shuffle": True}


class ReferenceFileError(ValueError):
    """A reference file that is missing, unreadable or not of this layout (one line, naming it)."""


def reference_dir() -> Path:
    d = Path(os.environ.get("WAVE_REFERENCE_DIR", ROOT / "verification" / "references"))
    return d if d.is_absolute() else ROOT / d


def reference_path(scene_name: str) -> Path:
    return reference_dir() / f"{scene_name}.h5"


@dataclasses.dataclass
class Level:
    spec: RunSpec
    run: RunResults      # receivers and attributes; the finest level also carries the snapshots
    provenance: dict


@dataclasses.dataclass
class StoredReference:
    path: Path
    scene: str
    scene_toml: str
    end: float
    reference: RunResults
    crosscheck: RunResults | None
    extrapolations: dict[str, dict | None]   # kind -> reference.Extrapolation.as_dict()
    levels: dict[str, list[Level]]           # kind -> levels, coarsest first
    numerics_versions: dict[str, int]        # method -> the version all its levels were run with
    built: dict
    summary: dict

    def stale_reasons(self, current: dict[str, int]) -> list[str]:
        """Why the reference is not current: each method whose declared numerics version differs."""
        return [f"{m} levels computed with numerics version {v}, the solver now declares {current[m]}"
                for m, v in sorted(self.numerics_versions.items()) if m in current and current[m] != v]


# --- writing --------------------------------------------------------------------------------

def _put_attr(obj, key: str, value) -> None:
    if isinstance(value, (dict, tuple)) or value is None:
        value = json.dumps(value)
    elif isinstance(value, list):
        value = np.asarray(value, dtype=float)
    obj.attrs[key] = value


def _write_run(g: h5py.Group, r: RunResults, snapshots: bool) -> None:
    for k, v in r.attrs.items():
        if k != "scene_toml":  # the root has the scene text once
            _put_attr(g, k, v)
    t_shared = None
    for name, tr in r.receivers.items():
        rg = g.create_group(f"receivers/{name}")
        if t_shared is not None and np.array_equal(tr.t, t_shared[()]):
            rg["t"] = t_shared  # a hard link: the receivers of one run share its time axis
        else:
            t_shared = rg.create_dataset("t", data=tr.t, **_COMPRESS)
        rg.create_dataset("u1", data=tr.u1, **_COMPRESS)
        rg.create_dataset("u3", data=tr.u3, **_COMPRESS)
    if snapshots and r.snapshots:
        sg = g.create_group("snapshots")
        sg.create_dataset("x1", data=r.snapshot_x1, **_COMPRESS)
        sg.create_dataset("x3", data=r.snapshot_x3, **_COMPRESS)
        for k, s in enumerate(r.snapshots):
            kg = sg.create_group(str(k))
            kg.attrs["t"] = s.t
            kg.create_dataset("u1", data=s.u1, **_COMPRESS)
            kg.create_dataset("u3", data=s.u3, **_COMPRESS)


def write_reference(path: Path, ref: StoredReference) -> Path:
    """Write `ref` to `path` atomically (a temporary name, renamed at the end)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".part{os.getpid()}")
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["scene"] = ref.scene
            f.attrs["scene_toml"] = ref.scene_toml
            f.attrs["end_time_s"] = ref.end
            f.attrs["built"] = json.dumps(ref.built)
            f.attrs["numerics_versions"] = json.dumps(ref.numerics_versions, sort_keys=True)
            f.attrs["summary"] = json.dumps(ref.summary, default=float)
            for kind, r in (("reference", ref.reference), ("crosscheck", ref.crosscheck)):
                if r is None:
                    continue
                g = f.create_group(kind)
                _write_run(g, r, snapshots=True)
                g.attrs["extrapolation"] = json.dumps(ref.extrapolations.get(kind))
            for kind, levels in ref.levels.items():
                for i, lv in enumerate(levels):
                    g = f.create_group(f"levels/{kind}/{i}")
                    _write_run(g, lv.run, snapshots=False)
                    g.attrs["spec"] = json.dumps(dataclasses.asdict(lv.spec))
                    g.attrs["provenance"] = json.dumps(lv.provenance)
        digest = integrity.sha256_of(tmp)
        tmp.replace(path)
        integrity.record(path, digest)  # <scene>.h5.sha256, committed beside the file
    finally:
        tmp.unlink(missing_ok=True)
    return path


# --- reading --------------------------------------------------------------------------------

def _read_run(g: h5py.Group, label: Path, scene_toml: str) -> RunResults:
    attrs = {k: _attr(v) for k, v in g.attrs.items() if k not in ("spec", "provenance", "extrapolation")}
    attrs = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in attrs.items()}
    attrs["scene_toml"] = scene_toml
    receivers = {n: Trace(*(np.asarray(rg[d][()], dtype=float) for d in ("t", "u1", "u3")))
                 for n, rg in g["receivers"].items()}
    x1 = x3 = None
    snaps = []
    if "snapshots" in g:
        s = g["snapshots"]
        x1, x3 = s["x1"][()], s["x3"][()]
        for k in sorted((k for k in s if k not in ("x1", "x3")), key=int):
            snaps.append(Snapshot(float(s[k].attrs["t"]), s[k]["u1"][()], s[k]["u3"][()]))
    return RunResults(label, attrs, receivers, x1, x3, snaps, None)


def _spec(d: dict) -> RunSpec:
    return RunSpec(**(d | {"extra": tuple(d.get("extra", ()))}))


def read_reference(path: Path) -> StoredReference:
    """Read a stored reference; ReferenceFileError (one line naming the file) when it cannot, or when
    it differs from the checksum recorded beside it (`<scene>.h5.sha256`, verification/runs/integrity.py).
    A file without a recorded checksum is trusted if it reads in full, and its checksum recorded."""
    if not path.exists():
        raise ReferenceFileError(f"{shown(path)}: no such reference file")
    c = integrity.check(path)
    if c.bad:
        raise ReferenceFileError(f"{shown(path)}: damaged, {c.detail}")
    if c.status == "unrecorded":
        digest = integrity.sha256_of(path)
        ref = _read_reference(path)
        try:
            integrity.record(path, digest)
        except OSError:
            return ref  # a read-only store: trusted for this run
        print(f"[reference] {shown(path)}: no checksum was recorded beside it; it reads in full, so it is now "
              f"recorded in {integrity.sidecar(path).name}", file=sys.stderr)
        return ref
    return _read_reference(path)


def _read_reference(path: Path) -> StoredReference:
    try:
        with h5py.File(path, "r") as f:
            if _attr(f.attrs.get("format")) != FORMAT:
                raise ReferenceFileError(f"{shown(path)}: not a reference file of format {FORMAT}")
            toml = _attr(f.attrs["scene_toml"])
            runs = {k: _read_run(f[k], Path(f"{path}#{k}"), toml) for k in KINDS if k in f}
            extrap = {k: json.loads(_attr(f[k].attrs["extrapolation"])) for k in KINDS if k in f}
            levels: dict[str, list[Level]] = {}
            for kind in KINDS:
                if f"levels/{kind}" not in f:
                    continue
                group = f[f"levels/{kind}"]
                levels[kind] = [Level(_spec(json.loads(_attr(group[i].attrs["spec"]))),
                                      _read_run(group[i], Path(f"{path}#levels/{kind}/{i}"), toml),
                                      json.loads(_attr(group[i].attrs["provenance"])))
                                for i in sorted(group, key=int)]
            out = StoredReference(path=path, scene=_attr(f.attrs["scene"]), scene_toml=toml,
                                  end=float(f.attrs["end_time_s"]), reference=runs["reference"],
                                  crosscheck=runs.get("crosscheck"), extrapolations=extrap, levels=levels,
                                  numerics_versions=json.loads(_attr(f.attrs["numerics_versions"])),
                                  built=json.loads(_attr(f.attrs["built"])),
                                  summary=json.loads(_attr(f.attrs["summary"])))
    except (OSError, KeyError, ValueError, TypeError, IndexError) as e:
        if isinstance(e, ReferenceFileError):
            raise
        raise ReferenceFileError(f"{shown(path)}: unreadable reference file ({type(e).__name__}: "
                                 f"{integrity.one_line(e)})") from None
    # The finest level's snapshots are the ones its extrapolation carries (stored once).
    for kind, lv in levels.items():
        r = runs.get(kind)
        if lv and r is not None and r.snapshots:
            fine = lv[-1].run
            fine.snapshot_x1, fine.snapshot_x3, fine.snapshots = r.snapshot_x1, r.snapshot_x3, r.snapshots
    return out
