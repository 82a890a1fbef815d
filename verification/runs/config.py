"""Which runs the report makes for each built-in scene, and which one is the reference.

The reference for a scene is built from the finest FEM runs (formulation.md §5, contract §5): FEM
at the scene's degree at three cell sizes -- a coarser one, the scene's, and half the scene's --
combined by Richardson extrapolation of the two finest with the order observed over the three
(verification/analysis/reference.py). The independent cross-check is EFIT treated the same way: twice the
scene's spacing, the scene's, and half of it (run as CROSSCHECK_SETTINGS says). Their
difference is the reference's own uncertainty, reported beside every error, together with the
finest runs' differences from the extrapolations. Both run on the mirror half of the symmetric
plates (CROSSCHECK_SETTINGS, REFERENCE_SETTINGS).
Scenes in RAISED_LEVELS (scenes/reference_levels.toml) use the levels given there instead (both
seed plates: finer ones). The runs are made by `./suite reference build` and kept in
verification/references/ (verification/truth/reference_build.py); the report only reads them.

Which method is the reference and which the cross-check is the registry's policy (methods.toml,
verification/runs/methods.py: fem and efit); each method's runs use the MPI ranks its entry gives (the FEM
2: it scales with ranks, not threads), so every method uses the machine's two cores.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from verification.runs.methods import registry
from verification.runs.runner import METHODS, ROOT, RunSpec
from verification.runs.runner import scene_spacing as runner_scene_spacing

REPORT_SCENES = {
    "steel_plate": "scenes/steel_plate.toml",
    "cfrp_plate": "scenes/cfrp_plate.toml",
    # the steel plate under a traction patch: the same report, plus its exact part (EXACT_SCENES)
    "steel_plate_traction": "scenes/steel_plate_traction.toml",
}
# The same report on the coarse CI scenes (`report --ci`): what the browser test opens.
CI_REPORT_SCENES = {
    "steel_plate_ci": "scenes/steel_plate_ci.toml",
    "cfrp_plate_ci": "scenes/cfrp_plate_ci.toml",
    "steel_plate_traction_ci": "scenes/steel_plate_traction_ci.toml",
}
# Scenes with an exact half-space reference (`python3 -m verification exact`, verification/truth/exact.py):
# the seed's steel plate with its displacement patch (the dynamic frictionless punch) and with a
# traction patch (Lamb's problem), and their coarse CI variants.
EXACT_SCENES = {
    "steel_plate": "scenes/steel_plate.toml",
    "steel_plate_ci": "scenes/steel_plate_ci.toml",
    "steel_plate_traction": "scenes/steel_plate_traction.toml",
    "steel_plate_traction_ci": "scenes/steel_plate_traction_ci.toml",
}
REGRESSION_SCENES = {"steel_plate_ci": "scenes/steel_plate_ci.toml"}
# Baselines beside the three methods' (label -> method, solver options): the best MPS variant on
# the cell lattice (drp: the lowest error at A at every l0 measured on steel_plate, README "MPS
# variants") and on the face-aligned lattice (drp/face, README "MPS face-aligned lattice").
# drp/face/axis: the same with drp's stabilisation moduli per axis and component (mps/README.md
# "Axis moduli"; on steel its shear moduli differ from the isotropic kappa, so the baseline checks
# that code path).
REGRESSION_VARIANTS = {"mps_drp": ("mps", ("--variant", "drp")),
                      "mps_drp_face": ("mps", ("--variant", "drp", "--boundary", "face")),
                      "mps_drp_face_axis": ("mps", ("--variant", "drp", "--boundary", "face",
                                                    "--stabilisation", "axis"))}
# The MPS variants the report runs itself on the exact scenes (EXACT_SCENES), at the scene's spacing,
# beside the three methods: the best on each lattice, for REGRESSION_VARIANTS' reasons. Every other
# MPS run of such a scene in the cache (convergence studies: other spacings, other variants) joins
# them in the report's variants table and exact part.
EXACT_SCENE_VARIANTS = REGRESSION_VARIANTS
# The best MPS treatment the suite has measured (docs/mps_variants.md: drp on the face-aligned lattice,
# the lowest error at A of every variant at every l0 on the three report scenes), run by the report
# on every report scene at the scene's spacing: its own row in the headline beside the seed's, with
# its own wall time and time to 3 % and 1 % (its series only; the seed's row has the seed's).
# Beside it drp/face/axis, drp with the material's axis moduli (docs/mps_variants.md "Axis moduli"):
# on cfrp_plate 3.1 % at A at 0.1 mm against drp/face's 11.4 %, on steel within 0.2 points of it.
HEADLINE_VARIANTS = {"mps_drp_face": REGRESSION_VARIANTS["mps_drp_face"],
                     "mps_drp_face_axis": REGRESSION_VARIANTS["mps_drp_face_axis"]}
# Finer spacings at which the report runs a headline variant too (scene name -> label -> spacings,
# m), so that a fresh clone's report has the point where the MPS reaches 1 % at A in its
# time-to-error columns: steel_plate's drp/face at 0.05 mm (0.94 % against the reference, 0.69 %
# against the exact solution; about 40 s on 2 cores since the composite stencil), cfrp_plate's
# drp/face/axis at 0.05 mm (drp/face reaches 1 % there only at 0.025 mm, 0.77 %, several minutes:
# the convergence study's).
HEADLINE_FINER_SPACINGS = {"steel_plate": {"mps_drp_face": (5e-5,)},
                           "cfrp_plate": {"mps_drp_face_axis": (5e-5,)}}
# A small smooth-source scene where the references must agree at the cross-method tier.
CROSS_METHOD_SCENE = "scenes/block_ricker_ci.toml"

REFERENCE_REFINEMENT = 2   # finest reference level = scene FEM cell size / this
CROSSCHECK_REFINEMENT = 2  # finest cross-check level = scene EFIT spacing / this
# The coarsest level: the largest of these multiples of the scene's cell size that tiles the
# domain and puts cell faces at the patch edges (the FEM's requirement; 2 does not for the seed's
# 0.5 mm cells and patch edges at 47.5 / 52.5 mm, 5/3 does).
COARSE_FACTORS = (2.0, 5.0 / 3.0, 1.5, 4.0 / 3.0)


def ranks(method: str) -> int:
    """The MPI ranks of a method's runs (its registry entry)."""
    return registry()[method].ranks


# Levels in place of the default three, by scene name and method, coarsest first (m): data beside
# the scenes (scenes/reference_levels.toml).
_LEVELS_TOML = tomllib.loads((ROOT / "scenes" / "reference_levels.toml").read_text())
RAISED_LEVELS = {(name, method): tuple(float(x) for x in levels)
                 for name, table in _LEVELS_TOML.items()
                 for method, levels in table.items() if not method.endswith("_options")}
# Solver options the levels of a scene run with, beyond REFERENCE_SETTINGS / CROSSCHECK_SETTINGS
# (`<method>_options` beside the levels: steel_plate's FEM levels on the mesh graded towards the
# patch edges).
LEVEL_OPTIONS = {(name, key.removesuffix("_options")): tuple(str(x) for x in opts)
                 for name, table in _LEVELS_TOML.items()
                 for key, opts in table.items() if key.endswith("_options")}
# How the EFIT cross-check runs (RunSpec fields), whatever the scene says:
# * at the stability limit (courant 1: dt = 0.99 of the limit the power iteration finds). The
#   staggered grid's temporal dispersion (phase too fast) offsets its spatial dispersion (too
#   slow), most at the largest stable step, and the step count halves. Measured on steel_plate at
#   0.025 mm: rel-L2 at A against the FEM reference 1.88 % at courant 0.5, 1.34 % at 1.0.
# * on the half x1 >= W/2 with a mirror plane (efit_solver --mirror-x1): the seed's plates are
#   symmetric about the patch centre; the histories equal the whole plate's to 1e-14
#   (EfitProperties.MirrorHalfEqualsWholePlate) at half the cells.
# The coarse CI scenes run the same way (until the blow-up monitor's reference took the first
# sample after the source, courant 1 at 0.5 mm, a step of 1/9 of the pulse, stopped as a false
# blow-up at step 10; tests/test_monitor.cpp).
# (the registry's policy, methods.toml: crosscheck_courant, crosscheck_options)
_CROSSCHECK = {k: v for k, v in (("courant", registry().crosscheck_courant),
                                 ("extra", registry().crosscheck_options)) if v is not None}
CROSSCHECK_SETTINGS = {name: _CROSSCHECK for name in (*REPORT_SCENES, *CI_REPORT_SCENES)}
# How the FEM reference levels run: on the mirror half too (fem_solver --mirror-x1: u1 = 0 on the
# plane x1 = W/2; the histories, snapshots and energy equal the whole plate's to 2e-14,
# FemKernel.MirrorHalfEqualsWholePlate, the stability limit to 1e-9) at half the DoFs and about
# half the wall time. The scene's own FEM run stays the whole plate, as MPS and EFIT do.
# (the registry's policy: reference_options)
_REFERENCE = {"extra": registry().reference_options}
REFERENCE_SETTINGS = {name: _REFERENCE for name in (*REPORT_SCENES, *CI_REPORT_SCENES)}


def scene_table(scene_file: str) -> dict:
    p = Path(scene_file)
    return tomllib.loads((p if p.is_absolute() else ROOT / p).read_text())


def scene_spacing(scene_file: str, method: str) -> float:
    p = Path(scene_file)
    return runner_scene_spacing(p if p.is_absolute() else ROOT / p, method)


def scene_runs(scene_file: str) -> dict[str, RunSpec]:
    """The three methods at the scene's own resolutions."""
    return {m: RunSpec(m, scene_file, ranks=ranks(m)) for m in METHODS}


def _tiles(table: dict, h: float) -> bool:
    """h divides the domain and puts faces at the patch edges (to 1e-9 of a cell)."""
    src = table["source"]
    lengths = (table["domain"]["width"], table["domain"]["height"],
               src["center"] - 0.5 * src["width"], src["center"] + 0.5 * src["width"])
    return all(abs(x / h - round(x / h)) < 1e-9 * max(1.0, x / h) for x in lengths)


def level_specs(scene_file: str, method: str) -> list[RunSpec]:
    """Three levels of `method`, coarsest first: the reference's or the cross-check's (the registry's
    policy: fem, efit)."""
    h = scene_spacing(scene_file, method)
    crosscheck = method == registry().crosscheck
    fine = h / (CROSSCHECK_REFINEMENT if crosscheck else REFERENCE_REFINEMENT)
    table = scene_table(scene_file)
    coarse = next((float(f"{f * h:.12g}") for f in COARSE_FACTORS if _tiles(table, f * h)), None)
    # No coarser level tiles the scene (a coarse CI scene): refine once more instead.
    levels = (coarse, h, fine) if coarse is not None else (h, fine, fine / 2)
    levels = RAISED_LEVELS.get((table.get("name"), method), levels)
    how = dict((CROSSCHECK_SETTINGS if crosscheck else REFERENCE_SETTINGS).get(table.get("name"), {}))
    how["extra"] = (*how.get("extra", ()), *LEVEL_OPTIONS.get((table.get("name"), method), ()))
    spacing = lambda x: None if x == h else x  # noqa: E731 (the scene's own: one cache entry)
    return [RunSpec(method, scene_file, spacing=spacing(x), ranks=ranks(method), **how) for x in levels]


def end_time(scene_file: str) -> float:
    end = scene_table(scene_file)["time"]["end"]
    if isinstance(end, str):
        raise ValueError(f"{scene_file}: the report needs a numeric time.end")
    return float(end)
