"""Reader for the suite's results files (the same HDF5 layout for MPS, EFIT and FEM)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import h5py
import numpy as np

# The standard attributes are data shared with the C++ writer: common/standard_attributes.tsv.
STANDARD_ATTRIBUTES_FILE = Path(__file__).resolve().parents[2] / "common" / "standard_attributes.tsv"


@dataclasses.dataclass(frozen=True)
class StandardAttribute:
    name: str
    type: str     # float | int | str
    kind: str     # contract (every results file has it) | standard (written since the shared time loop)
    set_by: str
    meaning: str


def _standard_attributes() -> tuple[StandardAttribute, ...]:
    out = []
    for n, line in enumerate(STANDARD_ATTRIBUTES_FILE.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.split("\t")
        if len(fields) != 5:
            raise ValueError(f"{STANDARD_ATTRIBUTES_FILE}:{n}: expected 5 tab-separated fields, got {len(fields)}")
        out.append(StandardAttribute(*fields))
    return tuple(out)


STANDARD_ATTRIBUTES = _standard_attributes()
# What a reader requires of every results file, old or new.
REQUIRED_ATTRIBUTES = tuple(a.name for a in STANDARD_ATTRIBUTES if a.kind == "contract")


class ResultsLayoutError(ValueError):
    """A results file that does not follow the contract's layout."""


@dataclasses.dataclass
class Trace:
    t: np.ndarray
    u1: np.ndarray
    u3: np.ndarray

    @property
    def magnitude(self) -> np.ndarray:
        return np.hypot(self.u1, self.u3)


@dataclasses.dataclass
class Snapshot:
    t: float
    u1: np.ndarray  # [n3, n1]
    u3: np.ndarray

    @property
    def magnitude(self) -> np.ndarray:
        return np.hypot(self.u1, self.u3)


@dataclasses.dataclass
class RunResults:
    path: Path
    attrs: dict
    receivers: dict[str, Trace]
    snapshot_x1: np.ndarray | None
    snapshot_x3: np.ndarray | None
    snapshots: list[Snapshot]
    energy: dict[str, np.ndarray] | None

    @property
    def method(self) -> str:
        return self.attrs["method"]


def _attr(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_results(path: str | Path) -> RunResults:
    """Read one results file; raise ResultsLayoutError naming what is missing."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        attrs = {k: _attr(v) for k, v in f.attrs.items()}
        missing = [k for k in REQUIRED_ATTRIBUTES if k not in attrs]
        if missing:
            raise ResultsLayoutError(f"{path}: missing root attributes {missing}")
        if "receivers" not in f:
            raise ResultsLayoutError(f"{path}: no /receivers group")
        receivers = {}
        for name, g in f["receivers"].items():
            for d in ("t", "u1", "u3"):
                if d not in g:
                    raise ResultsLayoutError(f"{path}: /receivers/{name}/{d} missing")
            t, u1, u3 = (np.asarray(g[d][()], dtype=float) for d in ("t", "u1", "u3"))
            if not (len(t) == len(u1) == len(u3)):
                raise ResultsLayoutError(f"{path}: /receivers/{name} datasets differ in length")
            receivers[name] = Trace(t, u1, u3)
        x1 = x3 = None
        snapshots = []
        if "snapshots" in f:
            s = f["snapshots"]
            x1, x3 = np.asarray(s["x1"][()]), np.asarray(s["x3"][()])
            keys = sorted((k for k in s.keys() if k not in ("x1", "x3")), key=int)
            for k in keys:
                g = s[k]
                u1, u3 = np.asarray(g["u1"][()]), np.asarray(g["u3"][()])
                if u1.shape != (len(x3), len(x1)):
                    raise ResultsLayoutError(f"{path}: /snapshots/{k}/u1 has shape {u1.shape}")
                snapshots.append(Snapshot(float(g.attrs["t"]), u1, u3))
        energy = None
        if "energy" in f:
            energy = {k: np.asarray(f["energy"][k][()]) for k in ("t", "kinetic", "strain")}
    return RunResults(path, attrs, receivers, x1, x3, snapshots, energy)
