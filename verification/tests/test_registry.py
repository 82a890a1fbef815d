"""The methods registry (methods.toml, verification/runs/methods.py) and a solver the suite did not write
joined to it by one entry (examples/fd_solver).

Tiers: harness units (the registry's command lines equal the contract's, bad entries are one line
naming the key); the example solver through `convergence` and the report is cross-method (its
errors against the stored reference fall at an order above 1)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from verification.runs import methods
from verification.tests.conftest import ROOT

EXAMPLE_ENTRY = ROOT / "examples" / "fd_solver" / "methods_entry.toml"


def registry_with(tmp_path: Path, extra: str) -> Path:
    p = tmp_path / "methods.toml"
    p.write_text((ROOT / "methods.toml").read_text() + "\n" + extra)
    return p


# Harness unit: the registry gives the three built-in solvers the suite's command line (contract §3),
# argument for argument as the harness wrote it before the registry.
def test_the_registry_gives_the_contract_command_lines():
    from verification.runs.runner import METHODS, RunSpec, build_dir
    reg = methods.load(ROOT / "methods.toml")
    assert reg.names == METHODS == ("mps", "efit", "fem")
    assert (reg.reference, reg.crosscheck) == ("fem", "efit")
    assert reg["fem"].ranks == 2 and reg["mps"].ranks == 1
    spec = RunSpec("efit", "scenes/steel_plate_ci.toml", spacing=2.5e-4, end=1e-6, courant=1.0,
                   extra=("--mirror-x1",))
    assert spec.command(Path("out.h5"), threads=2) == [
        str(build_dir() / "bin" / "efit_solver"), str(ROOT / "scenes" / "steel_plate_ci.toml"), "-o", "out.h5",
        "--spacing", "0.00025", "--end", "1e-06", "--courant", "1.0", "--threads", "2", "--quiet", "--mirror-x1"]
    fem = RunSpec("fem", "scenes/steel_plate_ci.toml", ranks=2)
    assert fem.command(Path("o.h5"), threads=2, quiet=False)[:6] == [
        "mpirun", "--allow-run-as-root", "--oversubscribe", "--quiet", "-np", "2"]
    assert fem.command(Path("o.h5"), threads=2)[-3:] == ["--threads", "1", "--quiet"]


BAD = {
    "no command": ('[methods.x]\nlabel = "X"\n', "methods.x.command: missing"),
    "unknown key": ('[methods.x]\ncommand = ["a", "{scene}", "{output}"]\nrank = 2\n', "methods.x.rank: not a registry key"),
    "placeholder": ('[methods.x]\ncommand = ["a", "{scene}", "{out}"]\n', "unknown placeholder 'out'"),
    "no output": ('[methods.x]\ncommand = ["a", "{scene}"]\n', "must contain {scene} and {output}"),
    "no version": ('[methods.x]\ncommand = ["a", "{scene}", "{output}"]\n',
                   "methods.x.numerics_version: an integer is needed when describe = false"),
    "bad option": ('[methods.x]\ncommand = ["a", "{scene}", "{output}"]\nspacing = ["--h"]\ndescribe = true\n',
                   "methods.x.spacing: must contain {spacing}"),
    "ranks": ('[methods.x]\ncommand = ["a", "{scene}", "{output}"]\nranks = 0\ndescribe = true\n',
              "methods.x.ranks: must be a positive integer"),
    "sources": ('[methods.x]\ncommand = ["a", "{scene}", "{output}"]\ndescribe = true\nsources = ["nowhere"]\n',
                "methods.x.sources: 'nowhere' is not in the repository"),
}


# Harness unit: a registry entry that cannot be used is one line naming its key, before anything runs.
@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_registry_entry_is_one_line_naming_the_key(tmp_path, case):
    text, message = BAD[case]
    path = registry_with(tmp_path, text)
    with pytest.raises(methods.RegistryError, match=None) as e:
        methods.load(path)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_a_bad_registry_stops_every_command_with_one_line(tmp_path):
    path = registry_with(tmp_path, "")
    path.write_text(path.read_text().replace('reference = "fem"', 'reference = "fe"'))
    proc = subprocess.run([sys.executable, "-m", "verification", "regress"], cwd=ROOT, capture_output=True, text=True,
                          env=os.environ | {"WAVE_METHODS": str(path)}, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"suite: error: {path}: policy.reference: 'fe' is not a registered method (mps, efit, fem)"]


@pytest.fixture(scope="module")
def example(tmp_path_factory, ci_report_run):
    """A registry with the example solver's entry added, and a results folder of its own: a copy of
    the CI report's (the three built-in solvers' runs are cached there; only the example runs)."""
    base = tmp_path_factory.mktemp("registry")
    shutil.copytree(ci_report_run[0], base / "results")
    reg = registry_with(base, EXAMPLE_ENTRY.read_text())
    env = os.environ | {"WAVE_METHODS": str(reg), "WAVE_RESULTS_DIR": str(base / "results")}
    return base, env


# Cross-method: the example solver, one registry entry and no harness change, through a convergence
# study against the stored reference of the CI traction scene.
def test_the_example_solver_runs_a_convergence_study(example):
    base, env = example
    proc = subprocess.run([sys.executable, "-m", "verification", "convergence", "--scene", "steel_plate_traction_ci",
                           "--method", "fd2", "--spacings", "1e-3,5e-4,2.5e-4", "--quiet"], cwd=ROOT,
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    (out,) = (base / "results").glob("convergence_steel_plate_traction_ci_fd2*.json")
    study = json.loads(out.read_text())
    rows = sorted(study["rows"], key=lambda r: -r["spacing"])
    assert [r["spacing"] for r in rows] == [1e-3, 5e-4, 2.5e-4]
    errors = [r["rel_l2"] for r in rows]
    # It converges: the error at A falls at each halving, over the last one at an order above 1 (a
    # second-order scheme with a first-order face; measured 23.1, 15.6, 6.5 %: 1.27 over the last
    # pair, 0.92 over the three, the 1 mm run not yet asymptotic; 1.6 against the exact solution
    # over 0.5-0.125 mm).
    assert errors[0] > errors[1] > 2.0 * errors[2], errors


# Cross-method: the report runs it beside the three on a CI scene, in the headline, the runs and the
# linearity check, with its registry label.
def test_the_report_runs_a_registered_solver(example, tmp_path):
    base, env = example
    proc = subprocess.run([sys.executable, "-m", "verification", "report", "--ci", "--scene",
                           "steel_plate_traction_ci", "--quiet", "--out", str(tmp_path / "report")], cwd=ROOT,
                          capture_output=True, text=True, env=env, timeout=1200)
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "report" / "summary.json").read_text())["scenes"]["steel_plate_traction_ci"]
    assert s["runs"]["fd2"]["spacing"] == 5e-4
    assert 0.01 < s["runs"]["fd2"]["errors"]["A"]["rel_l2"] < 0.5
    assert s["homogeneity"]["fd2"]["passed"]
    assert "fd2" in s["headline"]["methods"]
    page = (tmp_path / "report" / "index.html").read_text()
    assert "FD2 (the numpy example)" in page
    assert "running fd2 steel_plate_traction_ci" in proc.stderr          # the example computed ...
    assert "running mps steel_plate_traction_ci\n" not in proc.stderr      # ... the built-in ones cached


# Harness unit: the reference policy is data too. With the example solver as the cross-check the
# reference build plans its levels (a dry run: nothing computed), with the policy's options.
def test_the_policy_names_the_cross_check(tmp_path):
    reg = registry_with(tmp_path, EXAMPLE_ENTRY.read_text())
    reg.write_text(reg.read_text().replace('crosscheck = "efit"\ncrosscheck_options = ["--mirror-x1"]\n'
                                           'crosscheck_courant = 1.0', 'crosscheck = "fd2"'))
    assert methods.load(reg).crosscheck == "fd2"
    proc = subprocess.run([sys.executable, "-m", "verification", "reference", "build", "--scene",
                           "steel_plate_traction_ci", "--dry-run"], cwd=ROOT, capture_output=True, text=True,
                          env=os.environ | {"WAVE_METHODS": str(reg), "WAVE_RESULTS_DIR": str(tmp_path / "results")},
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = [ln.split() for ln in proc.stderr.splitlines() if ln.strip().startswith("crosscheck")]
    assert len(lines) == 3 and all(ln[1] == "fd2" for ln in lines), proc.stderr
    assert not any("--mirror-x1" in ln or "courant=1" in ln for ln in lines)
    assert any(ln.strip().startswith("reference  fem") and "--mirror-x1" in ln for ln in proc.stderr.splitlines())


# Harness unit: `reference build --rerun METHOD` plans that method's levels to be computed again
# though the stored reference holds them (a dry run: nothing computed, nothing deleted), and
# leaves the other method's levels where they are.
def test_rerun_plans_the_methods_levels_again(tmp_path):
    def plan(*extra):
        proc = subprocess.run([sys.executable, "-m", "verification", "reference", "build", "--scene",
                               "steel_plate_traction_ci", "--dry-run", *extra], cwd=ROOT, capture_output=True,
                              text=True, env=os.environ | {"WAVE_RESULTS_DIR": str(tmp_path / "results")},
                              timeout=120)
        assert proc.returncode == 0, proc.stderr
        return [ln for ln in proc.stderr.splitlines() if ln.strip().startswith(("reference ", "crosscheck "))]
    before, after = plan(), plan("--rerun", "efit")
    assert len(before) == len(after) == 6
    assert all("in the stored reference" in ln for ln in before), before
    assert all(("to run" in ln) == ln.strip().startswith("crosscheck") for ln in after), after
