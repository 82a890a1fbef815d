"""Where an MPS run's error lives (`./suite decompose`, the report's "Where the MPS error lives"):
the run's error against the scene's best truth (truth/best.py) split into parts measured by runs
that change one thing each. The parts and their definitions: verification/decompose.py's docstring
and docs/mps_variants.md "Where the error lives"."""
from __future__ import annotations

import subprocess

import numpy as np

from verification.analysis import metrics
from verification.analysis.results import RunResults

# (a): the leap-frog's error is second order in dt, so u(c) - u(0) = (16/15) (u(c) - u(c/4)).
TIME_FACTOR = 16.0 / 15.0

# (f): the error in the frequencies the lattice carries with fewer than this many particles per
# wavelength of the qP wave along x3 (the direct wave to the receivers below the patch).
BAND_PPW = 10.0


class DecomposeError(ValueError):
    """Bad input to the decompose command (one line)."""


def _option(extra: tuple[str, ...], name: str, default: str) -> str:
    for i, a in enumerate(extra):
        if a == name and i + 1 < len(extra):
            return extra[i + 1]
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return default


def _without(extra: tuple[str, ...], name: str) -> tuple[str, ...]:
    out, skip = [], False
    for a in extra:
        if skip:
            skip = False
            continue
        if a == name:
            skip = True
            continue
        if not a.startswith(name + "="):
            out.append(a)
    return tuple(out)


def _vector(run_: RunResults, rec: str, t: np.ndarray) -> np.ndarray:
    u1, u3 = metrics.resample(run_.receivers[rec], t)
    return np.concatenate([u1, u3])


def band_norms(x: np.ndarray, dt: float, f_cut: float) -> tuple[float, float]:
    """The 2-norms of the parts of x (the samples of a window, spacing dt, zero-padded to twice its
    length) below and above f_cut: an orthogonal split (Parseval), so their squares add to
    |x|^2."""
    n = 2 * len(x)
    X = np.fft.rfft(x, n)
    w = np.full(len(X), 2.0)  # each positive frequency stands for its negative twin
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    p = w * np.abs(X) ** 2 / n
    high = np.fft.rfftfreq(n, dt) >= f_cut
    return float(np.sqrt(p[~high].sum())), float(np.sqrt(p[high].sum()))


def band_split(err: np.ndarray, star: np.ndarray, dt: float, f_cut: float, norm: float) -> dict:
    """(f) of a receiver: the error (u1 and u3 stacked, each len // 2 samples) and the truth below
    and above f_cut, each relative to the truth's norm."""
    m = len(err) // 2
    e1, e3 = band_norms(err[:m], dt, f_cut), band_norms(err[m:], dt, f_cut)
    s1, s3 = band_norms(star[:m], dt, f_cut), band_norms(star[m:], dt, f_cut)
    return {"f_cut_hz": f_cut, "ppw": BAND_PPW,
            "error_below": float(np.hypot(e1[0], e3[0]) / norm), "error_above": float(np.hypot(e1[1], e3[1]) / norm),
            "truth_above": float(np.hypot(s1[1], s3[1]) / norm)}


def lattice_offset(x: float, l0: float, boundary: str) -> float:
    """The distance from x to the nearest particle of the lattice along one axis, in l0."""
    q = x / l0 - (0.5 if boundary == "cell" else 0.0)
    return abs(q - round(q))


def plane_wave(variant: str, boundary: str, l0: float, courant: float, depth: float, material: dict,
               stabilisation: str = "isotropic") -> dict:
    from verification.runs.runner import build_dir
    mode = "row" if variant == "seed" else ("lattice" if boundary == "face" else "row")
    exe = build_dir() / "bin" / "mps_plane_wave"
    mat = [f"{float(material[k]):.17g}" for k in ("rho", "C11", "C13", "C33", "C55")]
    p = subprocess.run([str(exe), variant, mode, f"{l0:.17g}", f"{courant:.17g}", f"{depth:.17g}", *mat,
                        stabilisation], capture_output=True, text=True)
    if p.returncode != 0:
        return {"error": (p.stderr.strip().splitlines() or ["mps_plane_wave failed"])[-1]}
    line = p.stdout.strip()
    # "...: rel-L2 0.0079; best shift +0.50 ns = ...; rel-L2 after the shift 0.0070"
    rel = float(line.split("rel-L2 ")[1].split(";")[0])
    shift_ns = float(line.split("best shift ")[1].split(" ns")[0])
    return {"rel_l2": rel, "shift_ns": shift_ns, "mode": mode}


def decompose(scene: str, spacing: float | None, extra: tuple[str, ...], threads: int | None = None,
              quiet: bool = True) -> dict:
    """The decomposition of one MPS run (module docstring) as a summary dict."""
    from verification.runs.runner import RunSpec, run
    from verification.truth.best import TruthError, scene_table, truth
    try:
        scene_file, table = scene_table(scene)
        tr = truth(scene_file, table)
    except TruthError as e:
        raise DecomposeError(str(e)) from None
    given = _option(extra, "--courant", "")
    courant = float(given or table.get("time", {}).get("courant", 0.5))
    base_extra = _without(extra, "--courant")
    variant = _option(extra, "--variant", table.get("mps", {}).get("variant", "seed"))
    boundary = _option(extra, "--boundary", table.get("mps", {}).get("boundary", "cell"))
    stabilisation = _option(extra, "--stabilisation", table.get("mps", {}).get("stabilisation", "isotropic"))
    l0 = float(spacing if spacing is not None else table.get("mps", {}).get("spacing", 0.1e-3))
    scene_rel = str(scene_file)
    show = not quiet

    def mps(c: float | None, opts: tuple[str, ...] = base_extra) -> RunResults:
        # c None: the scene's own courant (the same cache entry as the report's and a study's run)
        return run(RunSpec("mps", scene_rel, spacing=spacing, courant=c, extra=opts),
                   threads=threads, show_progress=show, label="decompose")

    own = float(given) if given else None
    base = mps(own)
    fine_dt = mps(courant / 4)
    src = table.get("source", {})
    uniform_patch = src.get("kind", "displacement") == "displacement" and src.get("profile", "uniform") == "uniform"
    edge_run, edge_sign, edge_note, dist = None, 0.0, None, 0.0
    treatment = str(base.attrs.get("patch_edge", "prescribed"))
    if not uniform_patch:
        edge_note = "no patch edge (a traction or hann source)"
    elif variant == "seed":
        edge_note = "the seed has the prescribed edge only"
    else:
        other = "prescribed" if treatment == "spring" else "spring"
        edge_run = mps(own, _without(base_extra, "--patch-edge") + ("--patch-edge", other))
        # D = u(prescribed) - u(spring): +1 in the direction of a wider patch
        edge_sign = 1.0 if other == "prescribed" else -1.0
        # The spring run says how much wider (in l0) its patch would be prescribed (the solver's
        # patch_edge_width_l0, mps/README.md "Patch edge").
        sprung = base if treatment == "spring" else edge_run
        if int(sprung.attrs.get("patch_edge_springs", 0)) == 0:
            edge_run, edge_note = None, "no particle sits near an edge here: both treatments are the same source"
        else:
            dist = float(sprung.attrs["patch_edge_width_l0"])
    receivers = {r["name"]: r for r in table.get("receivers", [])}
    mat = table["material"]
    f_cut = float(np.sqrt(float(mat["C33"]) / float(mat["rho"]))) / (BAND_PPW * l0)
    planes: dict[float, dict] = {}  # by depth: receivers at one depth share the plane wave
    out = {"scene": tr.scene, "variant": variant, "boundary": boundary, "stabilisation": stabilisation,
           "spacing": l0, "courant": courant,
           "extra": list(extra), "patch_edge": treatment,
           "wall_time_s": float(base.attrs.get("wall_time_s", float("nan"))),
           "runs": {"base": str(base.path), "quarter_courant": str(fine_dt.path)}
           | ({"other_edge": str(edge_run.path)} if edge_run is not None else {}),
           "receivers": {}, "notes": []}
    if edge_note:
        out["notes"].append(f"(d) edges: {edge_note}")
    for rec, tt in tr.traces.items():
        end = tr.windows[rec]
        t = tt.t[tt.t <= end * (1 + 1e-12)]
        star = np.concatenate([tt.u1[: len(t)], tt.u3[: len(t)]])
        norm = float(np.linalg.norm(star))
        u = _vector(base, rec, t)
        err = u - star
        row = {"truth": tr.kinds[rec], "window_end_s": end, "total": float(np.linalg.norm(err) / norm)}
        dt_part = TIME_FACTOR * (u - _vector(fine_dt, rec, t))
        row["time"] = float(np.linalg.norm(dt_part) / norm)
        row["at_dt_to_0"] = float(np.linalg.norm(err - dt_part) / norm)
        if len(t) > 1:
            row["bands"] = band_split(err, star, float(t[1] - t[0]), f_cut, norm)
        if edge_run is not None:
            d = edge_sign * (_vector(edge_run, rec, t) - u)
            dd = float(d @ d)
            coef = float(err @ d) / dd if dd > 0 else 0.0
            row["edge"] = float(abs(coef) * np.sqrt(dd) / norm)
            row["rest"] = float(np.linalg.norm(err - coef * d) / norm)
            # D is `dist` l0 of patch width: the run's own width excess is coef * dist
            row["edge_width_excess_l0"] = float(coef * dist)
        x1, x3 = float(receivers[rec]["x1"]), float(receivers[rec]["x3"])
        on = lattice_offset(x1, l0, boundary) < 1e-6 and lattice_offset(x3, l0, boundary) < 1e-6
        row["sampling"] = "on a particle: none" if on else "between particles (bilinear): not separated"
        if 0.0 < x3 < float(table["domain"]["height"]):
            if x3 not in planes:
                planes[x3] = plane_wave(variant, boundary, l0, courant, x3, table["material"], stabilisation)
            row["plane_wave"] = planes[x3]
        out["receivers"][rec] = row
    return out


HEADER = ["receiver", "truth", "error", "(a) moves with dt", "at dt → 0", "(d) edge part", "edge width excess",
          "rest (after the edge part)", "(b+c) plane wave to its depth", "(e) sampling",
          f"(f) error above {BAND_PPW:g} particles per qP wavelength (the truth's share there)"]


def rows(d: dict) -> list[list[str]]:
    """The decomposition as table rows under HEADER, one a receiver (the command's Markdown and the
    report's table)."""
    pct = lambda x: "–" if x is None else f"{100 * x:.2f} %"  # noqa: E731
    out = []
    for rec, r in d["receivers"].items():
        pw = r.get("plane_wave", {})
        out.append([rec, f"{r['truth']} to {r['window_end_s'] * 1e6:.1f} µs", pct(r["total"]), pct(r["time"]),
                    pct(r["at_dt_to_0"]), pct(r.get("edge")),
                    f"{r['edge_width_excess_l0']:+.3f} l0" if "edge_width_excess_l0" in r else "–",
                    pct(r.get("rest")), pct(pw.get("rel_l2")), r["sampling"], _bands(r.get("bands"))])
    return out


def _bands(b: dict | None) -> str:
    if not b:
        return "–"
    return (f"{100 * b['error_above']:.2f} % above {b['f_cut_hz'] / 1e6:.2f} MHz, {100 * b['error_below']:.2f} % "
            f"below ({100 * b['truth_above']:.2f} %)")
