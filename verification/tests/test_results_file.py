"""A results file written by the C++ writer (through the real front end of the probe solver),
read back by h5py with the contract layout; a failed run leaves no file."""
import subprocess

import h5py
import numpy as np
import pytest

from verification.analysis import tiers
from verification.analysis.results import REQUIRED_ATTRIBUTES, read_results
from verification.tests.conftest import ROOT, executable


def run_probe(tmp_path, *args, scene="steel_plate_ci.toml"):
    out = tmp_path / "probe.h5"
    cmd = [str(executable("wave_frontend_probe")), str(ROOT / "scenes" / scene), "-o", str(out),
           "--quiet", *args]
    return subprocess.run(cmd, capture_output=True, text=True), out


def test_layout_read_back_by_h5py(tmp_path):
    proc, out = run_probe(tmp_path)
    assert proc.returncode == 0, proc.stderr
    with h5py.File(out) as f:
        for key in REQUIRED_ATTRIBUTES:
            assert key in f.attrs, key
        assert f.attrs["method"] == "probe"
        assert "[material]" in f.attrs["scene_toml"]
        assert set(f["receivers"]) == {"A", "B", "C"}
        for name in ("A", "B", "C"):
            g = f["receivers"][name]
            assert g["t"].dtype == np.float64 and g["u1"].shape == g["t"].shape
    r = read_results(out)
    a = r.receivers["A"]
    # The probe records s(t - d/c_max) at A (d = 25 mm straight below the patch centre, c_max =
    # sqrt(C11/rho)): the reader must return exactly those samples.
    assert a.t[0] == 0.0 and a.t[-1] == pytest.approx(10e-6, rel=tiers.KERNEL)
    c = np.sqrt(282.7e9 / 7850.0)
    tau = a.t - 0.025 / c
    s = np.where((tau >= 0) & (tau <= 0.5e-6), 0.5e-6 * (1 - np.cos(2 * np.pi * tau / 0.5e-6)), 0)
    assert np.max(np.abs(a.u3 - s)) < tiers.KERNEL * 1e-6
    assert np.all(a.u1 == 0) and a.u3.max() > 0.5e-6


def test_snapshots_and_xdmf(tmp_path):
    proc, out = run_probe(tmp_path, scene="cfrp_plate.toml")
    assert proc.returncode == 0, proc.stderr
    r = read_results(out)
    assert [s.t for s in r.snapshots] == pytest.approx([2e-6, 4e-6, 6e-6, 8e-6], rel=tiers.KERNEL)
    assert r.snapshots[0].u1.shape == (len(r.snapshot_x3), len(r.snapshot_x1))
    assert r.snapshot_x1[-1] == pytest.approx(0.1) and r.snapshot_x3[-1] == pytest.approx(0.05)
    xdmf = out.with_suffix(".xdmf").read_text()
    assert "probe.h5:/snapshots/3/u3" in xdmf and 'CollectionType="Temporal"' in xdmf


@pytest.mark.parametrize("args,code", [(["--fail-at-step", "3"], 1), (["--blow-up-at", "4"], 3)])
def test_failed_run_leaves_no_file(tmp_path, args, code):
    proc, out = run_probe(tmp_path, *args)
    assert proc.returncode == code, proc.stderr
    assert not out.exists()
    assert not list(tmp_path.iterdir()), list(tmp_path.iterdir())  # no temporary left either


def test_sigint_stops_quickly_and_leaves_no_file(tmp_path):
    import signal
    import time
    out = tmp_path / "probe.h5"
    p = subprocess.Popen([str(executable("wave_frontend_probe")),
                          str(ROOT / "scenes" / "steel_plate_ci.toml"), "-o", str(out), "--quiet",
                          "--sleep-per-step", "0.05"], stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=10)
    assert time.monotonic() - t0 < 1.0
    assert p.returncode == 130, err
    assert not out.exists()


@pytest.mark.parametrize("method", ["mps", "efit", "fem"])
def test_describe_gives_the_numerics_version_the_results_carry(tmp_path, method):
    """`<solver> --describe` (JSON, no scene needed) names the numerics version that every results
    file of the solver carries: the harness's key for stored references and reference levels."""
    import json
    exe = executable(f"{method}_solver")
    d = json.loads(subprocess.run([str(exe), "--describe"], capture_output=True, text=True, check=True).stdout)
    assert d["method"] == method and isinstance(d["numerics_version"], int) and d["numerics_version"] >= 1
    out = tmp_path / "r.h5"
    proc = subprocess.run([str(exe), str(ROOT / "scenes" / "steel_plate_ci.toml"), "-o", str(out), "--quiet",
                           "--end", "1e-7"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert read_results(out).attrs["numerics_version"] == d["numerics_version"]


@pytest.mark.parametrize("method", ["mps", "efit", "fem"])
def test_describe_states_the_spacing_default_the_solver_runs_at(tmp_path, method):
    """The spacing key and default `--describe` states are what the solver runs at when a scene
    leaves the key out (the harness's cache keys spell the default out from it)."""
    import json
    import re
    exe = executable(f"{method}_solver")
    d = json.loads(subprocess.run([str(exe), "--describe"], capture_output=True, text=True, check=True).stdout)
    section, key = d["spacing_key"].split(".")
    assert section == method
    text = (ROOT / "scenes" / "steel_plate_ci.toml").read_text()
    # The scene's own spacing line for this method, removed: the solver falls back to its default.
    block = re.search(rf"\[{section}\]\n(.*?)(?=\n\[|\Z)", text, re.S)
    assert block and re.search(rf"^{key}\s*=", block.group(1), re.M), f"steel_plate_ci sets no {d['spacing_key']}"
    stripped = text.replace(block.group(0), f"[{section}]\n" + re.sub(rf"^{key}\s*=.*\n?", "", block.group(1),
                                                                           flags=re.M))
    scene = tmp_path / "default_spacing.toml"
    scene.write_text(stripped)
    out = tmp_path / "r.h5"
    # One step at the default spacing (the set-up is the cost).
    proc = subprocess.run([str(exe), str(scene), "-o", str(out), "--quiet", "--end", "1e-9"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert read_results(out).attrs["spacing"] == d["default_spacing"]


def test_describe_names_the_choices_the_parser_accepts(tmp_path):
    """Every scene choice `--describe` lists is what the parser accepts: a value outside the list
    is refused with that key and exactly that list (through the shared front end)."""
    import json
    d = json.loads(subprocess.run([str(executable("mps_solver")), "--describe"], capture_output=True,
                                  text=True, check=True).stdout)
    assert "seed" in d["choices"]["mps.variant"] and "polar" in d["choices"]["mps.rotation"]
    text = (ROOT / "scenes" / "steel_plate_ci.toml").read_text()
    for full_key, values in d["choices"].items():
        section, key = full_key.split(".")
        lines = text.splitlines()
        head = lines.index(f"[{section}]")
        body = [ln for ln in lines[head + 1:] if not ln.startswith(f"{key} ")]
        bad = "\n".join(lines[:head + 1] + [f'{key} = "bogus"'] + body[:]) + "\n"
        scene = tmp_path / f"{section}_{key}.toml"
        scene.write_text(bad)
        proc = subprocess.run([str(executable("wave_frontend_probe")), str(scene), "-o", str(tmp_path / "x.h5")],
                              capture_output=True, text=True)
        assert proc.returncode == 2, (full_key, proc.stderr)
        listed = ", ".join(f'"{v}"' for v in values)
        assert full_key in proc.stderr and listed in proc.stderr, (full_key, proc.stderr)
