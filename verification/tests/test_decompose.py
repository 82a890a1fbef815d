"""`./suite decompose` (verification/decompose.py): where an MPS run's error lives.

Tiers: the two edge treatments' decompositions are related by identities of the projection (the
same three runs, read from the other side: their width excesses differ by the edge distance, their
rests are equal) — kernel tier, round-off; bad input is a harness unit (one line, exit 2). The
numbers themselves are measured on the seed's plates (docs/mps_variants.md), not asserted here: on
the CI scene (l0 = 0.5 mm, five particles across the patch's half-width) they are pre-asymptotic."""
from __future__ import annotations

import contextlib
import io
import json
import shutil

import pytest

from verification.tests.conftest import results_dir_env
from verification.analysis import tiers

SCENE = "steel_plate_ci"
DRP_FACE = ["--", "--variant", "drp", "--boundary", "face"]


def decompose(args, results):
    from verification import cli
    out, err = io.StringIO(), io.StringIO()
    with results_dir_env(results), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(["decompose", *args])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def both(ci_report_run, tmp_path_factory):
    """The decomposition of drp/face on the CI scene with springs and with the prescribed edge, on a
    copy of the CI report's cache (its exact solution and runs)."""
    results = tmp_path_factory.mktemp("decompose") / "results"
    shutil.copytree(ci_report_run[0], results)
    out = {}
    for name, more in (("spring", []), ("prescribed", ["--patch-edge", "prescribed"])):
        code, stdout, stderr = decompose(["--scene", SCENE, "--quiet", *DRP_FACE, *more], results)
        assert code == 0, stderr
        path = stdout.strip().splitlines()[-1].split("wrote ", 1)[1]
        out[name] = json.loads(open(path).read())
    return out


# Kernel tier: e(prescribed) = e(spring) + D with D = u(prescribed) - u(spring), so the projection
# coefficients differ by 1 (the widths by the edge distance, l0 here: both edges on a particle) and
# the errors after removing the edge part are the same vector.
def test_the_two_treatments_are_one_projection_read_from_either_side(both):
    s, p = both["spring"], both["prescribed"]
    assert s["patch_edge"] == "spring" and p["patch_edge"] == "prescribed"
    assert set(s["receivers"]) == set(p["receivers"]) == {"A", "B", "C"}
    for rec in s["receivers"]:
        rs, rp = s["receivers"][rec], p["receivers"][rec]
        assert abs((rp["edge_width_excess_l0"] - rs["edge_width_excess_l0"]) - 1.0) < 1e3 * tiers.KERNEL, rec
        assert abs(rp["rest"] - rs["rest"]) <= 1e3 * tiers.KERNEL * rs["rest"], rec
        assert rs["sampling"].startswith("on a particle")
        for key in ("total", "time", "at_dt_to_0", "edge"):
            assert rs[key] > 0 and rp[key] > 0, (rec, key)
    assert "plane_wave" in s["receivers"]["A"] and "plane_wave" not in s["receivers"]["B"]  # B: on the bottom


# Harness unit: bad input is one line and exit 2.
@pytest.mark.parametrize("args, expect", [
    (["--scene", "no_such_scene"], "--scene"),
    (["--scene", SCENE, "--spacing", "-1"], "--spacing"),
])
def test_bad_input_is_one_line_and_exit_2(args, expect, tmp_path):
    code, _, err = decompose(args, tmp_path / "results")
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0], err


# Kernel tier: (f)'s split by frequency is orthogonal (Parseval: the squares of the parts add to the
# square of the whole) and puts a tone well above the cut, and only it, above.
def test_the_band_split_is_orthogonal_and_separates_a_high_tone():
    import numpy as np
    from verification.truth.decomposition import band_norms
    dt = 1e-9
    t = np.arange(2000) * dt
    env = np.exp(-(((t - 1e-6) / 3e-7) ** 2))
    low, high = np.sin(2 * np.pi * 1e6 * t) * env, 0.1 * np.sin(2 * np.pi * 50e6 * t) * env
    lo, hi = band_norms(low + high, dt, 10e6)
    assert abs(np.hypot(lo, hi) - np.linalg.norm(low + high)) <= 10 * tiers.KERNEL * np.linalg.norm(low + high)
    assert abs(hi - np.linalg.norm(high)) <= 1e3 * tiers.KERNEL * np.linalg.norm(high)
    assert abs(lo - np.linalg.norm(low)) <= 1e3 * tiers.KERNEL * np.linalg.norm(low)


# Kernel tier: each receiver's error is its parts below and above (f)'s cut (10 particles per qP
# wavelength along x3), in quadrature.
def test_each_receivers_error_splits_into_its_bands(both):
    import math
    for rec, r in both["spring"]["receivers"].items():
        b = r["bands"]
        assert b["f_cut_hz"] > 0 and b["ppw"] == 10.0
        assert abs(math.hypot(b["error_below"], b["error_above"]) - r["total"]) <= 1e3 * tiers.KERNEL * r["total"], rec
