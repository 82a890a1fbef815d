"""The three solvers' results files of one scene carry the same standard attributes
(common/standard_attributes.tsv) with the same meaning, through the one shared time loop.

Tier: kernel identities for the bookkeeping (types, step counts, times that add up exactly or to
round-off); the scene is steel_plate_ci cut to 2 us with a receiver interval (5) that does not
divide the step count, so every solver must still sample the last step."""
import subprocess

import h5py
import numpy as np
import pytest

from verification.analysis import tiers
from verification.analysis.results import STANDARD_ATTRIBUTES, read_results
from verification.tests.conftest import ROOT, executable

END = 2e-6
INTERVAL = 5
TYPES = {"float": (float, np.floating), "int": (int, np.integer), "str": (str,)}


@pytest.fixture(scope="module")
def three_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("standard")
    text = (ROOT / "scenes" / "steel_plate_ci.toml").read_text()
    assert "receiver_interval" not in text, "the scene sets its own receiver interval: adapt the test"
    scene = tmp / "awkward.toml"
    scene.write_text(text + f"\n[output]\nreceiver_interval = {INTERVAL}\n")
    files = {}
    for method in ("mps", "efit", "fem"):
        out = tmp / f"{method}.h5"
        cmd = [str(executable(f"{method}_solver")), str(scene), "-o", str(out), "--quiet", "--end", str(END)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        files[method] = out
    return files


def test_the_list_is_well_formed():
    names = [a.name for a in STANDARD_ATTRIBUTES]
    assert len(names) == len(set(names))
    assert {a.type for a in STANDARD_ATTRIBUTES} <= set(TYPES)
    assert {a.kind for a in STANDARD_ATTRIBUTES} == {"contract", "standard"}
    for needed in ("wall_time_s", "setup_time_s", "stepping_time_s", "stable_dt_limit", "stable_dt_safety"):
        assert needed in names


def test_every_standard_attribute_with_its_type(three_files):
    for method, path in three_files.items():
        with h5py.File(path) as f:
            for a in STANDARD_ATTRIBUTES:
                assert a.name in f.attrs, f"{method}: {a.name} missing"
                v = f.attrs[a.name]
                v = v.decode() if isinstance(v, bytes) else v
                assert isinstance(v, TYPES[a.type]), f"{method}: {a.name} = {v!r} is not {a.type}"


def test_the_same_meaning(three_files):
    for method, path in three_files.items():
        a = read_results(path).attrs
        assert a["method"] == method
        assert a["n_steps"] * a["dt"] == pytest.approx(END, rel=tiers.KERNEL)
        assert a["stable_dt"] == pytest.approx(a["stable_dt_safety"] * a["stable_dt_limit"], rel=tiers.KERNEL)
        assert a["stable_dt_limit"] == pytest.approx(2 / np.sqrt(a["stable_dt_lambda_max"]), rel=tiers.KERNEL)
        assert a["dt"] <= a["courant"] * a["stable_dt"] * (1 + tiers.KERNEL)
        # wall time is the whole run: set-up and stepping inside it, for all three alike
        assert 0 < a["setup_time_s"] and 0 < a["stepping_time_s"]
        assert a["setup_time_s"] + a["stepping_time_s"] <= a["wall_time_s"] * (1 + tiers.KERNEL)
        assert a["unknown_steps_per_s"] == pytest.approx(a["n_unknowns"] * a["n_steps"] / a["stepping_time_s"],
                                                         rel=tiers.KERNEL)
        assert a["stable_dt_method"] == {"fem": "lanczos", "efit": "homogeneous_grid_exact"}.get(method, "power_iteration")


def test_the_last_step_is_sampled_at_an_awkward_interval(three_files):
    for method, path in three_files.items():
        r = read_results(path)
        n = int(r.attrs["n_steps"])
        assert n % INTERVAL != 0, f"{method}: {n} steps: the interval is not awkward, change INTERVAL"
        expected = n // INTERVAL + 2  # 0, 5, 10, ..., and the last step
        for name, tr in r.receivers.items():
            assert len(tr.t) == expected, f"{method}/{name}: {len(tr.t)} samples, not {expected}"
            assert tr.t[-1] == pytest.approx(END, rel=tiers.KERNEL), f"{method}/{name}: last sample at {tr.t[-1]}"
            assert np.all(np.diff(tr.t[:-1]) == pytest.approx(INTERVAL * r.attrs["dt"], rel=1e-9))
