"""`./suite decompose --scene S [--spacing H] [-- MPS OPTIONS]`: where an MPS run's error lives.

The run's error against the scene's best truth (truth/best.py: the exact solution in each
receiver's window where one applies, else the stored reference), receiver by receiver, split into
parts measured by runs that change one thing each (docs/mps_variants.md "Where the error lives"):

(a) time      the part that moves with dt: the same run at a quarter of its courant number, the
              difference scaled by 16/15 (the leap-frog's second order: what is left at dt -> 0).
(d) edges     a uniform displacement patch's edges: the same run with the other edge treatment
              (`--patch-edge prescribed` for a run with springs, `spring` for a prescribed one;
              mps/README.md "Patch edge"); the error's projection on the difference of the two is
              the part an edge position explains, and its coefficient times the two treatments'
              edge distance is the run's width excess in l0. The seed has one treatment only.
(b+c) plane   a plane qP wave along x3 from the face to the receiver's depth (`mps_plane_wave`,
              the same variant, lattice, l0, courant and material; a full-width displacement
              source, no edges, against the exact s(t - x3 / sqrt(C33 / rho))):
              the operator along x3 and the face rows' transmission of a prescribed motion.
(e) sampling  the receiver on a particle: no interpolation error; between particles: bilinear,
              not separated here.
rest          the error after the edge part is removed.

The parts are sizes (rel-L2 of the truth), not a sum: they need not be orthogonal. Writes
results/decompose/<scene>_<label>.json (the report's "Where the MPS error lives" calls the same
function, verification/truth/decomposition.py); bad input is one line and exit 2.
"""
from __future__ import annotations

import json
import sys

from verification.truth.decomposition import HEADER, DecomposeError, decompose, rows

EXIT_BAD_INPUT = 2


def label_of(extra: tuple[str, ...], spacing: float | None) -> str:
    parts = [a.lstrip("-").replace("=", "-") for a in extra] + ([f"h{spacing:g}"] if spacing else [])
    return "_".join(parts) or "default"


def table_lines(d: dict) -> list[str]:
    """A Markdown table of the decomposition (one row a receiver)."""
    return ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)] + \
        ["| " + " | ".join(r) + " |" for r in rows(d)]


def add_arguments(p) -> None:
    p.add_argument("--scene", required=True, help="a scene name (steel_plate) or file")
    p.add_argument("--spacing", type=float, default=None, help="l0 in m (default the scene's mps.spacing)")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--quiet", action="store_true")
    p.add_argument("options", nargs="*", metavar="-- MPS OPTIONS",
                   help="mps_solver options after --, e.g. -- --variant drp --boundary face")


def main(args) -> int:
    from verification.runs.runner import results_dir
    extra = tuple(a for a in args.options if a != "--")
    if args.spacing is not None and not args.spacing > 0:
        print("decompose: --spacing: must be a positive length in m", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        d = decompose(args.scene, args.spacing, extra, args.threads, args.quiet)
    except DecomposeError as e:
        print(f"decompose: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = results_dir() / "decompose" / f"{d['scene']}_{label_of(extra, args.spacing)}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(d, indent=1) + "\n")
    tmp.replace(out)
    print(f"decompose: {d['scene']}, mps {' '.join(extra) or '(scene options)'}, l0 = {d['spacing']:g} m, "
          f"courant {d['courant']:g}, edges: {d['patch_edge']}")
    for line in table_lines(d):
        print(line)
    for n in d["notes"]:
        print(f"decompose: {n}")
    print(f"decompose: wrote {out}")
    return 0
