"""The best truth the suite has for a scene, receiver by receiver (what `./suite compare` and
`./suite decompose` score against): the exact half-space solution where one applies (truth/exact.py),
over that receiver's window; else the scene's stored reference (verification/references/<scene>.h5,
when it was built on the same scene text) over the whole run; else the receiver is not scored."""
from __future__ import annotations

import dataclasses
import sys
import tomllib
from pathlib import Path

from verification.analysis.results import Trace


class TruthError(ValueError):
    """A scene without a truth, or one that cannot be read (one line)."""


@dataclasses.dataclass
class Truth:
    scene: str
    traces: dict[str, Trace]
    windows: dict[str, float]          # receiver -> window end (s)
    kinds: dict[str, str]              # receiver -> "exact" | "reference"
    sources: dict[str, str]            # receiver -> where it comes from
    absent: dict[str, str]             # receiver -> why it has no truth
    uncertainty: dict[str, float]      # receiver -> the stored reference's uncertainty (rel-L2)


def scene_table(scene: str) -> tuple[Path, dict]:
    from verification.truth import exact
    try:
        path = exact.resolve_scene(scene)
        return path, tomllib.loads(path.read_text())
    except exact.ExactError as e:
        raise TruthError(f"--scene: {e}") from None
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise TruthError(f"--scene: {scene}: unreadable scene file ({e})") from None


def truth(scene_file: Path, table: dict) -> Truth:
    """The best truth per receiver (module docstring)."""
    from verification.truth import exact, reference_build
    from verification.truth.reference_file import ReferenceFileError, read_reference, reference_path
    from verification.runs.runner import results_dir
    name = table.get("name", scene_file.stem)
    receivers = [r["name"] for r in table.get("receivers", [])]
    t = Truth(name, {}, {}, {}, {}, {}, {})
    why_not_exact = None
    try:
        exact.problem_from_scene(table, str(scene_file))
    except exact.ExactError as e:
        why_not_exact = str(e)
    if why_not_exact is None:
        path = exact.cached_exact_path(scene_file, results_dir())
        if not path.exists():
            print(f"[compare] computing the exact solution of {name} (seconds a receiver; cached in "
                  f"{path.parent})", file=sys.stderr, flush=True)
        ex = exact.read_exact(exact.cached_exact(scene_file, results_dir()))
        for rec in ex.run.receivers:
            t.traces[rec] = ex.run.receivers[rec]
            t.windows[rec] = ex.window_end(rec)
            t.kinds[rec] = "exact"
            t.sources[rec] = f"exact half-space solution, until {t.windows[rec] * 1e6:.3f} µs"
        for rec, why in ex.left_out.items():
            t.absent[rec] = f"no exact solution ({why})"
    else:
        for rec in receivers:
            t.absent[rec] = f"no exact solution ({why_not_exact})"
    missing = [r for r in receivers if r not in t.traces]
    ref_path = reference_path(name)
    if missing and ref_path.exists():
        try:
            stored = read_reference(ref_path)
        except ReferenceFileError as e:
            raise TruthError(str(e)) from None
        if stored.scene_toml.strip() != scene_file.read_text().strip():
            for rec in missing:
                t.absent[rec] += f"; the stored reference {ref_path.name} was built on another text of the scene"
        else:
            unc = stored.summary.get("uncertainty", {})
            for rec in missing:
                if rec not in stored.reference.receivers:
                    continue
                t.traces[rec] = stored.reference.receivers[rec]
                t.windows[rec] = float(stored.end)
                t.kinds[rec] = "reference"
                u = unc.get(rec, {})
                t.uncertainty[rec] = u.get("uncertainty") if isinstance(u, dict) else u
                t.sources[rec] = f"stored reference ({ref_path.name}, built {stored.built.get('date', '?')}), 0 to " \
                                 f"{stored.end * 1e6:.3g} µs"
                t.absent.pop(rec, None)
    elif missing:
        for rec in missing:
            t.absent[rec] += "; no stored reference"
    if not t.traces:
        reasons = "; ".join(f"{r}: {why}" for r, why in t.absent.items()) or "the scene has no receivers"
        raise TruthError(f"{name}: nothing to compare with ({reasons}); build a stored reference with: "
                           f"{reference_build.build_command(name, str(scene_file))}")
    return t
