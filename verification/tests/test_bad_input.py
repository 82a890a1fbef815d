"""Bad input through all three real executables (no bad input may crash a solver or leave a
partial results file): every file in scenes/bad/, bad and
conflicting arguments, an unwritable output path, a missing scene, an absurd spacing, a forced
blow-up and SIGINT. Each: the right exit code, one line naming the key or argument, and no results
file (nor a temporary) left behind."""
import concurrent.futures
import os
import select
import signal
import subprocess
import time

import pytest

from verification.runs.runner import METHODS
from verification.tests.conftest import ROOT, executable

BAD = sorted((ROOT / "scenes" / "bad").glob("*.toml"))
CI_SCENE = ROOT / "scenes" / "steel_plate_ci.toml"


def expected_key(path):
    for line in path.read_text(errors="replace").splitlines():
        if line.startswith("# expect-key: "):
            return line[len("# expect-key: "):]
    raise AssertionError(f"{path} has no '# expect-key:' line")


def run(method, *args, tmp_path):
    out = tmp_path / "result.h5"
    proc = subprocess.run([str(executable(f"{method}_solver")), *map(str, args), "-o", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=300)
    return proc, out


def assert_refused(proc, out, tmp_path, key, code=2):
    msg = proc.stderr.strip()
    assert proc.returncode == code, f"exit {proc.returncode}: {msg}"
    assert key in msg, msg
    assert len(msg.splitlines()) == 1, msg
    assert not out.exists()
    assert not list(tmp_path.glob("result.h5*")), list(tmp_path.iterdir())


def test_there_are_enough_bad_scenes():
    assert len(BAD) >= 25


@pytest.mark.parametrize("method", METHODS)
def test_every_bad_scene_is_refused(method, tmp_path):
    # Two at a time (the machine's cores): fem_solver spends ~0.4 s loading deal.II's libraries.
    def check(scene):
        folder = tmp_path / scene.stem
        folder.mkdir()
        proc, out = run(method, scene, tmp_path=folder)
        key = expected_key(scene)
        msg = proc.stderr.strip()
        if proc.returncode != 2 or key not in msg or len(msg.splitlines()) != 1 or out.exists():
            return f"{scene.name}: exit {proc.returncode}: {msg}"
        return None
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        failures = [f for f in pool.map(check, BAD) if f]
    assert not failures, "\n".join(failures)


COMMON_BAD_ARGS = [
    (["--spacing", "-1"], "--spacing"),
    (["--spacing", "abc"], "--spacing"),
    (["--courant", "0"], "--courant"),
    (["--courant", "1.5"], "--courant"),          # above 1 without --force
    (["--end", "-1e-6"], "--end"),
    (["--threads", "-2"], "--threads"),
    (["--no-such-option"], "--no-such-option"),
]
SPACING_KEY = {"mps": "mps.spacing", "efit": "efit.spacing", "fem": "fem.cell_size"}
SOLVER_BAD_ARGS = {
    "mps": [(["--spacing", "1e-7"], "GiB"),        # absurd: refused with the memory estimate
            (["--neighbours", "stencil", "--jitter", "0.1"], "mps.neighbours"),  # conflicting
            (["--rotation", "euler"], "--rotation"),
            (["--n0", "median"], "--n0"),
            (["--re", "0.5"], "re_over_l0"),
            (["--boundary", "edge"], "--boundary"),
            (["--boundary", "face"], "mps.boundary"),  # the seed keeps its cell lattice
            (["--boundary", "face", "--variant", "drp", "--source-at-face"], "--source-at-face"),
            (["--stabilisation", "axis"], "mps.stabilisation"),  # drp only
            (["--variant", "corrected", "--stabilisation", "axis"], "mps.stabilisation"),
            (["--variant", "drp", "--stabilisation", "diagonal"], "--stabilisation")],
    "efit": [(["--spacing", "1e-7"], "GiB")],       # absurd: refused with the memory estimate
    "fem": [(["--spacing", "1e-7"], "fem.cell_size"),  # absurd: refused by its cell count, before the mesh
            (["--degree", "9"], "degree"),
            (["--spacing", "2e-3"], "fem.cell_size")],   # patch edges not on cell faces
}


@pytest.mark.parametrize("method", METHODS)
def test_bad_arguments_are_refused(method, tmp_path):
    not_dividing = [(["--spacing", "3e-4"], SPACING_KEY[method])]  # does not divide the domain
    for args, key in COMMON_BAD_ARGS + SOLVER_BAD_ARGS[method] + not_dividing:
        proc, out = run(method, CI_SCENE, *args, tmp_path=tmp_path)
        assert_refused(proc, out, tmp_path, key)


@pytest.mark.parametrize("method", METHODS)
def test_missing_scene_and_unwritable_output(method, tmp_path):
    proc, out = run(method, tmp_path / "nope.toml", tmp_path=tmp_path)
    assert_refused(proc, out, tmp_path, "cannot open")
    proc = subprocess.run([str(executable(f"{method}_solver")), str(CI_SCENE), "-o",
                           str(tmp_path / "no" / "such" / "dir" / "r.h5"), "--quiet"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "-o" in proc.stderr, proc.stderr


@pytest.mark.parametrize("method", METHODS)
def test_forced_blow_up_exits_3_naming_step_and_time(method, tmp_path):
    proc, out = run(method, CI_SCENE, "--courant", "1.2", "--force", tmp_path=tmp_path)
    assert_refused(proc, out, tmp_path, "step", code=3)
    assert "t =" in proc.stderr, proc.stderr


@pytest.mark.parametrize("method", METHODS)
def test_sigint_stops_within_a_second_and_leaves_no_file(method, tmp_path):
    """SIGINT once the time loop runs (its first progress line seen: the process has started
    stepping; fem_solver alone spends ~0.5 s loading deal.II before main can install a handler).
    The progress lines come every 0.3 s here (WAVE_PROGRESS_EVERY), not every 5 s."""
    out = tmp_path / "result.h5"
    # A long run that stays bounded: the MPS's default `polar` rotation grows slowly and blows up
    # within ~50 us on this scene (the stability suite's finding), so it runs with `bond` here.
    extra = ["--rotation", "bond"] if method == "mps" else []
    # Long enough to outlast the first progress line by far (the FEM's coarse CI mesh does 1e-2 s
    # in about 4 s on a fast machine).
    end = "1e-1" if method == "fem" else "1e-2"
    p = subprocess.Popen([str(executable(f"{method}_solver")), str(CI_SCENE), "-o", str(out),
                          "--end", end, *extra], stderr=subprocess.PIPE, text=True,
                         env=os.environ | {"WAVE_PROGRESS_EVERY": "0.3"})
    deadline = time.monotonic() + 120
    seen = ""
    while time.monotonic() < deadline:
        ready, _, _ = select.select([p.stderr], [], [], 1.0)
        if ready:
            line = p.stderr.readline()
            seen += line
            if "ETA" in line:  # a progress line (a blow-up message also names a step)
                break
        assert p.poll() is None, f"the run ended before the signal: {seen}"
    assert "ETA" in seen, f"no progress line within 120 s: {seen}"
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert time.monotonic() - t0 < 1.0, err
    assert p.returncode == 130, err
    assert "interrupted" in err
    assert not out.exists() and not list(tmp_path.glob("result.h5*"))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("value", ["0", "-1", "soon", "nan"])
def test_a_bad_progress_interval_is_refused(method, value, tmp_path):
    """WAVE_PROGRESS_EVERY (seconds between progress lines off a terminal) must be a positive number."""
    out = tmp_path / "result.h5"
    proc = subprocess.run([str(executable(f"{method}_solver")), str(CI_SCENE), "-o", str(out)],
                          capture_output=True, text=True, timeout=60, env=os.environ | {"WAVE_PROGRESS_EVERY": value})
    assert_refused(proc, out, tmp_path, "WAVE_PROGRESS_EVERY")
