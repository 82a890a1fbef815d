"""Which runs the report makes for each built-in scene, and which one is the reference.

The reference for a scene is the finest FEM run (formulation.md §5, contract §5): FEM at half the
scene's cell size at the scene's degree. The independent cross-check is EFIT at the finest spacing
this suite runs by default, the scene's own (halving it costs 8x: 30 min a scene on this machine).
Their difference is the reference's own uncertainty, reported beside every error, together with the
FEM's self-convergence (scene resolution against the reference).

FEM runs use 2 MPI ranks (the solver scales with ranks, not threads; one rank and two give the same
histories to 1e-14), so every method uses the machine's two cores.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from verification.runner import METHODS, ROOT, RunSpec
from verification.runner import scene_spacing as runner_scene_spacing

REPORT_SCENES = {
    "steel_plate": "scenes/steel_plate.toml",
    "cfrp_plate": "scenes/cfrp_plate.toml",
}
# The same report on the coarse CI scenes (`report --ci`): what the browser test opens.
CI_REPORT_SCENES = {
    "steel_plate_ci": "scenes/steel_plate_ci.toml",
    "cfrp_plate_ci": "scenes/cfrp_plate_ci.toml",
}
REGRESSION_SCENES = {"steel_plate_ci": "scenes/steel_plate_ci.toml"}
# A small smooth-source scene where the references must agree at the cross-method tier.
CROSS_METHOD_SCENE = "scenes/block_ricker_ci.toml"

REFERENCE_REFINEMENT = 2   # reference spacing = scene FEM cell size / this
CROSSCHECK_REFINEMENT = 1  # cross-check spacing = scene EFIT spacing / this
FEM_RANKS = 2


def scene_table(scene_file: str) -> dict:
    p = Path(scene_file)
    return tomllib.loads((p if p.is_absolute() else ROOT / p).read_text())


def scene_spacing(scene_file: str, method: str) -> float:
    p = Path(scene_file)
    return runner_scene_spacing(p if p.is_absolute() else ROOT / p, method)


def scene_runs(scene_file: str) -> dict[str, RunSpec]:
    """The three methods at the scene's own resolutions."""
    return {m: RunSpec(m, scene_file, ranks=FEM_RANKS if m == "fem" else 1) for m in METHODS}


def reference_spec(scene_file: str) -> RunSpec:
    h = scene_spacing(scene_file, "fem") / REFERENCE_REFINEMENT
    return RunSpec("fem", scene_file, spacing=h, ranks=FEM_RANKS)


def crosscheck_spec(scene_file: str) -> RunSpec:
    if CROSSCHECK_REFINEMENT == 1:
        return RunSpec("efit", scene_file)  # the same run (and cache entry) as the scene's EFIT
    h = scene_spacing(scene_file, "efit") / CROSSCHECK_REFINEMENT
    return RunSpec("efit", scene_file, spacing=h)


def end_time(scene_file: str) -> float:
    end = scene_table(scene_file)["time"]["end"]
    if isinstance(end, str):
        raise ValueError(f"{scene_file}: the report needs a numeric time.end")
    return float(end)
