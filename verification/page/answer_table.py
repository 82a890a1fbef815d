"""The answer table from a report's summary: per scene and headline row (the three methods and the
headline MPS treatments), the rel-L2 at A (against the stored reference, and against the exact solution
in A's window where the scene has one), the wall time, the time to 3 % and 1 % at A, and the
non-linearity at the scene's amplitude, as Markdown. README.md's table is this command's output
between its two markers, never typed by hand:

    python3 -m verification answer-table [report/summary.json] [--readme README.md]

With --readme the table between `<!-- answer-table: begin -->` and `<!-- answer-table: end -->`
is replaced (the file written whole to a temporary and renamed)."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from verification.runs.runner import ROOT

BEGIN, END = "<!-- answer-table: begin -->", "<!-- answer-table: end -->"
LABELS = {"mps": "MPS, the seed's formulation", "mps_drp_face": "MPS, drp/face",
          "mps_drp_face_axis": "MPS, drp/face with axis moduli", "efit": "EFIT", "fem": "FEM"}
ORDER = ("fem", "efit", "mps_drp_face", "mps_drp_face_axis", "mps")


def _time(cell: dict) -> str:
    w = cell.get("wall_time_s")
    if w is None:
        return "not reached"
    how = cell.get("how", "")
    prefix = "≤ " if how.startswith("at most") else "~" if how.startswith("extrapolated") else ""
    return f"{prefix}{w:.3g} s"


def table(summary: dict) -> str:
    rows = ["| scene | method | spacing | rel-L2 at A | vs exact at A | wall time | time to 3 % at A | time to 1 % at A "
            "| non-linearity |",
            "|---|---|---|---|---|---|---|---|---|"]
    for scene, entry in summary["scenes"].items():
        head = (entry or {}).get("headline")
        if not head:
            continue
        methods = head["methods"]
        for key in [k for k in ORDER if k in methods] + sorted(set(methods) - set(ORDER)):
            m = methods[key]
            tte = m["time_to_error"]
            h = m.get("homogeneity")
            ex = (m.get("rel_l2_exact") or {}).get("A")
            rows.append(f"| {scene} | {LABELS.get(key, key)} | {m['spacing'] * 1e3:.4g} mm | {m['rel_l2']['A']:.2%} | "
                        f"{'–' if ex is None else format(ex, '.2%')} | {m['wall_time_s']:.3g} s | {_time(tte['0.03'])} | {_time(tte['0.01'])} | "
                        f"{'–' if h is None else format(h['max'], '.0e')} |")
    date = summary.get("generated", "?")
    rows.append("")
    rows.append(f"From the summary of the report of {date} (`python3 -m verification answer-table`). rel-L2 at A is "
                "against the scene's stored reference over the whole run; vs exact at A, against the exact "
                "half-space solution over A's window (until a reflection can reach A; – where the scene has none); "
                "the time to an error "
                "is the fastest run of the method's series in the cache and the stored references (≤: its coarsest "
                "run is better already; ~: extrapolated).")
    return "\n".join(rows) + "\n"


def replace_in(text: str, new_table: str) -> str:
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"the file must hold the markers {BEGIN} and {END} once each, in that order")
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + new_table + text[b:]


def add_arguments(p) -> None:
    p.add_argument("summary", nargs="?", default=str(ROOT / "report" / "summary.json"))
    p.add_argument("--readme", default=None, help="replace the table between the markers in this file")


def main(args) -> int:
    path = Path(args.summary)
    try:
        summary = json.loads(path.read_text())
        out = table(summary)
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"suite answer-table: error: {path}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    if args.readme is None:
        sys.stdout.write(out)
        return 0
    readme = Path(args.readme)
    try:
        text = replace_in(readme.read_text(), out)
    except ValueError as e:
        print(f"suite answer-table: error: {readme}: {e}", file=sys.stderr)
        return 2
    tmp = readme.with_name(readme.name + f".part{os.getpid()}")
    try:
        tmp.write_text(text)
        tmp.replace(readme)
    finally:
        tmp.unlink(missing_ok=True)
    print(f"wrote the answer table into {readme}", file=sys.stderr)
    return 0
