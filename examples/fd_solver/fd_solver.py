#!/usr/bin/env python3
"""A small second-order finite-difference solver of the suite's scenes, in numpy: the example of a
solver the suite did not write, joined to it by one registry entry (README "Adding your solver",
examples/fd_solver/README.md).

The method: velocity-stress on a staggered grid (Virieux 1986), second order in space and time, for
the 2-D orthotropic plate of a scene (C11, C13, C33, C55, rho) with all four sides free and a
uniform normal traction patch on the face x3 = 0 (source.kind = "traction"). Grid of spacing h:
sigma11, sigma33 at the nodes (i h, j h); v1 at ((i + 1/2) h, j h); v3 at (i h, (j + 1/2) h); sigma13
at the cell centres. The free faces run through the normal-stress nodes: there the normal stress is
prescribed (zero, or -p(t) on the patch, with half weight at a node on a patch edge), the
tangential stress is taken antisymmetric across the face, and the face-parallel stress follows from
the prescribed one (sigma11 = (C11 - C13^2/C33) e11 + (C13/C33) sigma33 on x3 = 0, and so on).
Displacements are the velocities summed over the steps; a receiver samples them bilinearly.

Command line (the suite's, scenes_and_contract.md §3):
    fd_solver.py SCENE.toml -o RESULT.h5 [--spacing H] [--courant C] [--end T] [--threads N] [--quiet]
It writes the suite's results layout (contract §4), whole or not at all. Bad input: one line on
stderr and exit 2.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

NUMERICS_VERSION = 1
METHOD = "fd2"


class BadInput(ValueError):
    pass


def get(table: dict, key: str, kind=(int, float)):
    node = table
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise BadInput(f"{key}: missing")
        node = node[part]
    if not isinstance(node, kind) or isinstance(node, bool):
        raise BadInput(f"{key}: {node!r} is not of the expected type")
    return node


def positive(value: float, what: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise BadInput(f"{what}: {value!r} is not a positive number")
    return float(value)


def raised_cosine(t: np.ndarray | float, amplitude: float, period: float):
    t = np.asarray(t, dtype=float)
    return np.where((t >= 0) & (t <= period), amplitude * (1.0 - np.cos(2.0 * np.pi * t / period)), 0.0)


def read_scene(path: Path, args) -> dict:
    try:
        text = path.read_text()
        table = tomllib.loads(text)
    except OSError as e:
        raise BadInput(f"{path}: unreadable ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise BadInput(f"{path}: not TOML ({e})") from None
    kind = get(table, "source.kind", str)
    if kind != "traction":
        raise BadInput(f"source.kind: '{kind}': this example solver models a traction patch only")
    if get(table, "source.time_function", str) != "raised_cosine":
        raise BadInput("source.time_function: this example solver knows the raised cosine only")
    s = {"text": text, "name": get(table, "name", str)}
    for k in ("rho", "C11", "C13", "C33", "C55"):
        s[k] = float(get(table, f"material.{k}"))
    for k in ("rho", "C11", "C33", "C55"):
        positive(s[k], f"material.{k}")
    s["width"], s["height"] = (positive(get(table, f"domain.{k}"), f"domain.{k}") for k in ("width", "height"))
    s["center"], s["patch"] = float(get(table, "source.center")), positive(get(table, "source.width"), "source.width")
    s["amplitude"], s["period"] = float(get(table, "source.amplitude")), positive(get(table, "source.period"),
                                                                                  "source.period")
    s["end"] = positive(args.end if args.end is not None else get(table, "time.end"), "--end" if args.end else "time.end")
    s["courant"] = positive(args.courant if args.courant is not None else get(table, "time.courant"),
                            "--courant" if args.courant else "time.courant")
    if s["courant"] > 1:
        raise BadInput(f"courant: {s['courant']:g} is above the stability limit 1")
    h = args.spacing if args.spacing is not None else table.get("fd", {}).get("spacing", 5e-4)
    s["h"] = positive(h, "--spacing" if args.spacing is not None else "fd.spacing")
    for k in ("width", "height"):
        n = s[k] / s["h"]
        if abs(n - round(n)) > 1e-9 * n:
            raise BadInput(f"spacing {s['h']:g} m does not divide domain.{k} = {s[k]:g} m")
    s["receivers"] = []
    for r in table.get("receivers", []):
        name, x1, x3 = get(r, "name", str), float(get(r, "x1")), float(get(r, "x3"))
        if not (0 <= x1 <= s["width"] and 0 <= x3 <= s["height"]):
            raise BadInput(f"receivers.{name}: ({x1:g}, {x3:g}) m is not in the plate")
        s["receivers"].append((name, x1, x3))
    if not s["receivers"]:
        raise BadInput("receivers: none")
    return s


def bilinear(shape: tuple[int, int], x0: float, z0: float, h: float, x: float, z: float):
    """Flat indices and weights that sample a field of `shape` (rows along x3, node (0, 0) at
    (x0, z0)) at (x, z), bilinearly (clamped to the field at its edges)."""
    n3, n1 = shape
    fi = min(max((x - x0) / h, 0.0), n1 - 1.0)
    fj = min(max((z - z0) / h, 0.0), n3 - 1.0)
    i, j = min(int(fi), n1 - 2), min(int(fj), n3 - 2)
    a, b = fi - i, fj - j
    index = np.array([j * n1 + i, j * n1 + i + 1, (j + 1) * n1 + i, (j + 1) * n1 + i + 1])
    return index, np.array([(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b])


def run(s: dict, quiet: bool) -> dict:
    t0 = time.monotonic()
    h, rho = s["h"], s["rho"]
    c11, c13, c33, c55 = s["C11"], s["C13"], s["C33"], s["C55"]
    n1, n3 = round(s["width"] / h), round(s["height"] / h)
    cmax = math.sqrt(max(c11, c33) / rho)
    stable = h / (cmax * math.sqrt(2.0))
    dt = s["courant"] * stable
    steps = int(math.ceil(s["end"] / dt - 1e-9))
    dt = s["end"] / steps
    # Normal stresses at the nodes (n3 + 1, n1 + 1); v1 (n3 + 1, n1); v3 (n3, n1 + 1); s13 (n3, n1).
    s11 = np.zeros((n3 + 1, n1 + 1))
    s33 = np.zeros_like(s11)
    v1, v3 = np.zeros((n3 + 1, n1)), np.zeros((n3, n1 + 1))
    u1, u3 = np.zeros_like(v1), np.zeros_like(v3)
    s13 = np.zeros((n3, n1))
    x = np.arange(n1 + 1) * h
    weight = np.where(np.abs(x - s["center"]) < 0.5 * s["patch"] - 1e-9 * h, 1.0,
                      np.where(np.abs(np.abs(x - s["center"]) - 0.5 * s["patch"]) <= 1e-9 * h, 0.5, 0.0))
    face = c11 - c13 ** 2 / c33        # sigma11 on x3 = const faces per e11
    side = c33 - c13 ** 2 / c11        # sigma33 on x1 = const faces per e33
    rec_t = np.arange(steps + 1) * dt
    rec = {name: np.zeros((2, steps + 1)) for name, _, _ in s["receivers"]}
    taps = {name: (bilinear(u1.shape, 0.5 * h, 0.0, h, xr, zr), bilinear(u3.shape, 0.0, 0.5 * h, h, xr, zr))
            for name, xr, zr in s["receivers"]}
    ds13, dx13 = np.zeros((n3 + 1, n1)), np.zeros((n3, n1 + 1))
    e11, e33 = np.zeros((n3 + 1, n1 + 1)), np.zeros((n3 + 1, n1 + 1))
    before = np.zeros((2, n1 + 1))                   # the faces' prescribed s33 of the last step
    dtr = dt / rho
    last = time.monotonic()
    setup = time.monotonic() - t0
    for n in range(steps):
        # velocities to step n + 1/2: rho dv1/dt = d s11/dx1 + d s13/dx3, rho dv3/dt = d s13/dx1 + d s33/dx3
        ds13[1:-1] = s13[1:] - s13[:-1]
        ds13[0], ds13[-1] = 2.0 * s13[0], -2.0 * s13[-1]   # s13 antisymmetric across the faces
        v1 += dtr / h * (s11[:, 1:] - s11[:, :-1] + ds13)
        dx13[:, 1:-1] = s13[:, 1:] - s13[:, :-1]
        dx13[:, 0], dx13[:, -1] = 2.0 * s13[:, 0], -2.0 * s13[:, -1]
        v3 += dtr / h * (dx13 + s33[1:] - s33[:-1])
        u1 += dt * v1
        u3 += dt * v3
        # stresses to step n + 1, first as in the interior ...
        np.subtract(v1[:, 1:], v1[:, :-1], out=e11[:, 1:-1])    # e11 stays 0 on the sides,
        np.subtract(v3[1:], v3[:-1], out=e33[1:-1])             # e33 on the faces: set there below
        e11 /= h
        e33 /= h
        before[0], before[1] = s33[0], s33[-1]
        s11 += dt * (c11 * e11 + c13 * e33)
        s33 += dt * (c13 * e11 + c33 * e33)
        # ... then on the faces x3 = 0, H: s33 prescribed; e33 there follows from it
        # (C13 e11 + C33 e33 = d s33/dt), so s11 changes by (C11 - C13^2/C33) e11 dt + C13/C33 of s33's change
        target = (-raised_cosine((n + 1) * dt, s["amplitude"], s["period"]) * weight, 0.0)
        for j in (0, 1):
            row = 0 if j == 0 else -1
            s11[row] += dt * (face - c11) * e11[row] + c13 / c33 * (target[j] - before[j])
            s33[row] = target[j]
        # ... and on the sides x1 = 0, W: s11 = 0, s33 from e33 (e11 there is not needed)
        for i in (0, -1):
            s33[1:-1, i] += dt * (side - c33) * e33[1:-1, i]
            s11[:, i] = 0.0
        s13 += dt * c55 / h * ((v1[1:] - v1[:-1]) + (v3[:, 1:] - v3[:, :-1]))
        for name, ((i1, w1), (i3, w3)) in taps.items():
            rec[name][0, n + 1] = u1.ravel()[i1] @ w1
            rec[name][1, n + 1] = u3.ravel()[i3] @ w3
        if not np.isfinite(v1[0, 0]) or (n % 64 == 0 and not np.all(np.isfinite(v3))):
            raise FloatingPointError(f"the run blew up at step {n + 1}, t = {(n + 1) * dt:.4g} s")
        now = time.monotonic()
        if not quiet and now - last >= float(os.environ.get("WAVE_PROGRESS_EVERY", "5")):
            last = now
            print(f"{METHOD}: step {n + 1}/{steps}  t = {(n + 1) * dt * 1e6:.3f}/{s['end'] * 1e6:.3f} us  "
                  f"elapsed {now - t0:.1f}s", file=sys.stderr, flush=True)
    wall = time.monotonic() - t0
    unknowns = v1.size + v3.size + s11.size + s33.size + s13.size
    return {"t": rec_t, "receivers": rec, "dt": dt, "steps": steps, "stable": stable, "wall": wall, "setup": setup,
            "unknowns": unknowns}


def write(path: Path, s: dict, out: dict, courant: float) -> None:
    import h5py
    tmp = path.with_name(f"{path.name}.tmp{os.getpid()}")
    try:
        with h5py.File(tmp, "w") as f:
            attrs = {"method": METHOD, "scene": s["name"], "scene_toml": s["text"], "version": "example",
                     "numerics_version": NUMERICS_VERSION, "spacing": s["h"], "n_unknowns": out["unknowns"],
                     "threads": 1, "dt": out["dt"], "n_steps": out["steps"], "courant": courant,
                     "stable_dt": out["stable"], "wall_time_s": out["wall"], "setup_time_s": out["setup"]}
            for k, v in attrs.items():
                f.attrs[k] = v
            for name, data in out["receivers"].items():
                g = f.create_group(f"receivers/{name}")
                g["t"], g["u1"], g["u3"] = out["t"], data[0], data[1]
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="fd_solver.py", description=__doc__.splitlines()[0])
    p.add_argument("scene")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--spacing", type=float)
    p.add_argument("--courant", type=float)
    p.add_argument("--end", type=float)
    p.add_argument("--threads", type=int, help="accepted and ignored (numpy)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    try:
        s = read_scene(Path(args.scene), args)
        out = run(s, args.quiet)
    except BadInput as e:
        print(f"{METHOD}: error: {e}", file=sys.stderr)
        return 2
    except FloatingPointError as e:
        print(f"{METHOD}: error: {e}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"{METHOD}: interrupted", file=sys.stderr)
        return 130
    try:
        write(Path(args.output), s, out, s["courant"])
    except OSError as e:
        print(f"{METHOD}: error: {args.output}: {e.strerror or e}", file=sys.stderr)
        return 4
    return 0


if __name__ == "__main__":
    sys.exit(main())
