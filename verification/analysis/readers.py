"""Readers for receiver histories made anywhere, for `./suite compare` (verification/compare.py).

Each reader gives a `results.RunResults` (receivers as Traces in the suite's frame: x1 along the
loaded face, x3 into the plate, t from the source's t = 0) with whatever the input says of itself
in `attrs` (method, spacing, wall_time_s when it says them). Three formats:

* the suite's results layout (HDF5, contract §4): `/receivers/<name>/{t,u1,u3}`. A file another
  code wrote need not carry the suite's contract attributes; the ones it has are kept.
* plain CSV, one file per receiver, with a header naming the columns `t`, `u1`, `u3` (in any order,
  others ignored): a folder of `<receiver>.csv`, or a path with `{receiver}` in it
  (`out/run_{receiver}.csv`).
* SPECFEM2D's ASCII seismograms (`NET.STA.BXX.semd`, `NET.STA.BXZ.semd`: two columns, time and
  displacement, in SPECFEM2D's frame, z up), a folder of them; the station code is the receiver's
  name. The frame mapping is given (`Frame`): which of the file's components, with which sign, is
  u1 and u3, and the time shift onto the suite's axis.

A file that cannot be read is a `ReadError`: one line naming the file (and the line, for text).
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np

from verification.analysis.results import RunResults, Trace

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
SEMD = re.compile(r"^(?P<net>[^.]+)\.(?P<sta>[^.]+)\.(?P<chan>[A-Z0-9]{2}(?P<comp>[XYZ]))\.semd$")


class ReadError(ValueError):
    """An input that cannot be read as receiver histories (one line, naming it)."""


@dataclasses.dataclass(frozen=True)
class Frame:
    """How a file's components map onto the suite's: u1 = sign1 * <comp1>, u3 = sign3 * <comp3>,
    t_suite = t_file + time_shift. For SPECFEM2D the components are its X and Z. The default is
    its geometry alone (z up, x3 down: u3 = -Z), which is right for a force of the suite's sign."""
    u1: tuple[float, str] = (1.0, "X")
    u3: tuple[float, str] = (-1.0, "Z")
    time_shift: float = 0.0

    def describe(self) -> str:
        sign = lambda s: "+" if s > 0 else "-"  # noqa: E731
        return (f"u1 = {sign(self.u1[0])}{self.u1[1]}, u3 = {sign(self.u3[0])}{self.u3[1]}, "
                f"time shift {self.time_shift:+.6g} s")


def parse_frame(text: str, time_shift: float = 0.0) -> Frame:
    """'u1=-BXX,u3=+BXZ' (or the component letters alone, 'u1=-X,u3=+Z') -> Frame."""
    parts = {}
    for item in (p.strip() for p in text.split(",") if p.strip()):
        m = re.fullmatch(r"(u1|u3)\s*=\s*([+-]?)\s*([A-Z0-9]{0,2}[XZ])", item)
        if not m:
            raise ReadError(f"--frame: '{item}' is not of the form u1=-BXX or u3=+Z")
        parts[m.group(1)] = (-1.0 if m.group(2) == "-" else 1.0, m.group(3)[-1])
    if set(parts) != {"u1", "u3"}:
        raise ReadError(f"--frame: '{text}' must give both u1 and u3 (e.g. u1=-BXX,u3=+BXZ)")
    if parts["u1"][1] == parts["u3"][1]:
        raise ReadError(f"--frame: '{text}' maps u1 and u3 onto the same component {parts['u1'][1]}")
    return Frame(parts["u1"], parts["u3"], float(time_shift))


def _check_axis(label: str, t: np.ndarray) -> None:
    if len(t) < 2:
        raise ReadError(f"{label}: fewer than two samples")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ReadError(f"{label}: the time column is not strictly increasing")


def _trace(label: str, t, u1, u3) -> Trace:
    t, u1, u3 = (np.asarray(x, dtype=float) for x in (t, u1, u3))
    _check_axis(label, t)
    for name, u in (("u1", u1), ("u3", u3)):
        if not np.all(np.isfinite(u)):
            raise ReadError(f"{label}: {name} has a value that is not finite (NaN or inf)")
    return Trace(t, u1, u3)


# --- the results layout (HDF5) -----------------------------------------------------------------

def read_hdf5(path: Path) -> RunResults:
    import h5py

    from verification.analysis.results import _attr
    try:
        with h5py.File(path, "r") as f:
            attrs = {k: _attr(v) for k, v in f.attrs.items()}
            if "receivers" not in f:
                raise ReadError(f"{path}: no /receivers group (the results layout, contract §4)")
            receivers = {}
            for name, g in f["receivers"].items():
                missing = [d for d in ("t", "u1", "u3") if d not in g]
                if missing:
                    raise ReadError(f"{path}: /receivers/{name}/{missing[0]} missing")
                t, u1, u3 = (g[d][()] for d in ("t", "u1", "u3"))
                if not (len(t) == len(u1) == len(u3)):
                    raise ReadError(f"{path}: /receivers/{name}: t, u1 and u3 differ in length")
                receivers[name] = _trace(f"{path}: /receivers/{name}", t, u1, u3)
    except OSError as e:
        raise ReadError(f"{path}: unreadable HDF5 file ({e})") from None
    attrs.setdefault("format", "results layout (HDF5)")
    return RunResults(path, attrs, receivers, None, None, [], None)


# --- CSV, one file per receiver ----------------------------------------------------------------

def read_csv_trace(path: Path, time_shift: float = 0.0) -> Trace:
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise ReadError(f"{path}: unreadable ({getattr(e, 'strerror', None) or e})") from None
    rows = [(n, ln) for n, ln in enumerate(lines, 1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise ReadError(f"{path}: empty")
    header = [h.strip().lower() for h in rows[0][1].split(",")]
    cols = {}
    for key in ("t", "u1", "u3"):
        if key not in header:
            raise ReadError(f"{path}:{rows[0][0]}: the header names no column '{key}' "
                            f"(it has {', '.join(header)}; expected t,u1,u3)")
        cols[key] = header.index(key)
    data = np.empty((len(rows) - 1, 3))
    for i, (n, ln) in enumerate(rows[1:]):
        fields = ln.split(",")
        if len(fields) != len(header):
            raise ReadError(f"{path}:{n}: {len(fields)} fields, the header has {len(header)}")
        try:
            data[i] = [float(fields[cols[k]]) for k in ("t", "u1", "u3")]
        except ValueError:
            raise ReadError(f"{path}:{n}: not a number in '{ln.strip()}'") from None
    return _trace(str(path), data[:, 0] + time_shift, data[:, 1], data[:, 2])


def read_csv(pattern: str, receivers: list[str], time_shift: float = 0.0) -> RunResults:
    """`pattern` is a folder of <receiver>.csv or a path with '{receiver}' in it. Receivers without
    a file are absent (the comparison names one it needs)."""
    p = Path(pattern)
    template = str(p / "{receiver}.csv") if p.is_dir() else pattern
    out = {}
    for name in receivers:
        f = Path(template.replace("{receiver}", name))
        if f.is_file():
            out[name] = read_csv_trace(f, time_shift)
    if not out:
        raise ReadError(f"{pattern}: no CSV file for any receiver of the scene ({', '.join(receivers)}; "
                        f"looked for {template.replace('{receiver}', receivers[0]) if receivers else template})")
    return RunResults(Path(pattern.replace("{receiver}", "*")), {"format": "CSV"}, out, None, None, [], None)


# --- SPECFEM2D ASCII seismograms -----------------------------------------------------------------

def _read_semd(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ReadError(f"{path}: unreadable ({getattr(e, 'strerror', None) or e})") from None
    t, u = [], []
    for n, ln in enumerate(text.splitlines(), 1):
        if not ln.strip():
            continue
        fields = ln.split()
        if len(fields) != 2:
            raise ReadError(f"{path}:{n}: {len(fields)} columns, a SPECFEM2D seismogram has 2 (time, value)")
        try:
            t.append(float(fields[0]))
            u.append(float(fields[1]))
        except ValueError:
            raise ReadError(f"{path}:{n}: not a number in '{ln.strip()}'") from None
    return np.array(t), np.array(u)


def read_specfem2d(folder: Path, frame: Frame, stations: dict[str, str] | None = None) -> RunResults:
    """The seismograms in `folder`, one receiver a station (its code, or `stations[receiver]`), in
    the suite's frame by `frame`. Both components of a station must be there, on one time axis."""
    found: dict[str, dict[str, Path]] = {}
    for f in sorted(Path(folder).iterdir()):
        m = SEMD.match(f.name)
        if m:
            found.setdefault(m.group("sta"), {})[m.group("comp")] = f
    if not found:
        raise ReadError(f"{folder}: no SPECFEM2D seismograms (NET.STA.BX?.semd)")
    by_station = {v: k for k, v in (stations or {}).items()}
    out = {}
    for sta, comps in found.items():
        need = {frame.u1[1], frame.u3[1]}
        lacking = sorted(need - set(comps))
        if lacking:
            raise ReadError(f"{folder}: station {sta} has no {lacking[0]} component "
                            f"(found {', '.join(p.name for p in comps.values())})")
        (t1, x1), (t3, x3) = _read_semd(comps[frame.u1[1]]), _read_semd(comps[frame.u3[1]])
        if len(t1) != len(t3) or np.max(np.abs(t1 - t3)) > 1e-9 * max(np.max(np.abs(t1)), 1e-300):
            raise ReadError(f"{folder}: station {sta}: its {frame.u1[1]} and {frame.u3[1]} files have "
                            "different time columns")
        name = by_station.get(sta, sta)
        out[name] = _trace(str(comps[frame.u1[1]]), t1 + frame.time_shift, frame.u1[0] * x1,
                           frame.u3[0] * x3)
    return RunResults(Path(folder), {"format": "SPECFEM2D ASCII seismograms", "frame": frame.describe()},
                      out, None, None, [], None)


# --- any of them ---------------------------------------------------------------------------------

def detect(spec: str) -> str:
    """'hdf5', 'csv' or 'specfem2d' for an input argument; ReadError when it is none of them."""
    p = Path(spec)
    if "{receiver}" in spec:
        return "csv"
    if p.is_dir():
        names = [f.name for f in p.iterdir()]
        if any(SEMD.match(n) for n in names):
            return "specfem2d"
        if any(n.endswith(".csv") for n in names):
            return "csv"
        raise ReadError(f"{spec}: a folder with neither SPECFEM2D seismograms (*.semd) nor CSV files (*.csv)")
    if not p.exists():
        raise ReadError(f"{spec}: no such file or folder")
    try:
        with open(p, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise ReadError(f"{spec}: unreadable ({e.strerror})") from None
    if head == HDF5_SIGNATURE:
        return "hdf5"
    if p.suffix == ".semd":
        raise ReadError(f"{spec}: give the folder of the SPECFEM2D seismograms ({p.parent}), not one file")
    if p.suffix == ".csv":
        raise ReadError(f"{spec}: give a folder of <receiver>.csv or a path with {{receiver}} in it, not one file")
    raise ReadError(f"{spec}: not an HDF5 results file, a folder of CSV or SPECFEM2D files, or a {{receiver}} pattern")


def read_any(spec: str, receivers: list[str], frame: Frame = Frame(),
             stations: dict[str, str] | None = None) -> RunResults:
    kind = detect(spec)
    if kind == "hdf5":
        return read_hdf5(Path(spec))
    if kind == "csv":
        return read_csv(spec, receivers, frame.time_shift)
    return read_specfem2d(Path(spec), frame, stations)
