"""Checkpoint and restart through the three real executables (wave/checkpoint.hpp, README
"Checkpoint and restart"): a run stopped at a step (--stop-at-step, or SIGTERM) and continued with
--restart ends with the same results file data as one that was never stopped, bit for bit
(tier: kernel identity, exact); another run's checkpoint, a damaged one and a missing one are
refused with one line and exit 2; a checkpoint that cannot be written leaves the previous one whole."""
import hashlib
import os
import resource
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

from verification.tests.conftest import ROOT, executable

CI_SCENE = ROOT / "scenes" / "steel_plate_ci.toml"
MPIRUN = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--quiet"]

# (method, extra options, MPI ranks or None)
CASES = [
    ("efit", [], None),
    ("efit", ["--mirror-x1"], None),
    ("mps", [], None),
    ("mps", ["--variant", "drp", "--boundary", "face"], None),
    ("fem", [], 1),
    ("fem", [], 2),
]


def command(method, out, *args, ranks=None, threads=2):
    cmd = [str(executable(f"{method}_solver")), str(CI_SCENE), "-o", str(out), "--quiet", *map(str, args)]
    if ranks:
        return MPIRUN + ["-np", str(ranks)] + cmd + ["--threads", "1"]
    return cmd + ["--threads", str(threads)]


def run(method, out, *args, ranks=None, **kw):
    return subprocess.run(command(method, out, *args, ranks=ranks, **kw), capture_output=True, text=True,
                          timeout=600)


def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
                out[name] = obj[()]
        f.visititems(visit)
    return out


def assert_same_data(a, b):
    da, db = datasets(a), datasets(b)
    assert sorted(da) == sorted(db)
    for k in da:
        assert da[k].shape == db[k].shape, k
        assert np.array_equal(da[k], db[k], equal_nan=True), f"{k}: max |diff| {np.max(np.abs(da[k] - db[k]))}"


@pytest.mark.parametrize("method,extra,ranks", CASES, ids=[f"{m}{''.join(e)}-{r or 'omp'}" for m, e, r in CASES])
def test_a_run_stopped_and_restarted_equals_one_never_stopped(tmp_path, method, extra, ranks):
    whole, resumed, ck = tmp_path / "whole.h5", tmp_path / "resumed.h5", tmp_path / "run.ckpt"
    p = run(method, whole, *extra, ranks=ranks)
    assert p.returncode == 0, p.stderr
    with h5py.File(whole, "r") as f:
        n_steps = int(f.attrs["n_steps"])
    stop = n_steps // 3
    p = run(method, resumed, *extra, "--checkpoint", ck, "--stop-at-step", stop, ranks=ranks)
    assert p.returncode == 75, p.stderr
    assert f"stopped at step {stop} of {n_steps}" in p.stderr and "--restart" in p.stderr, p.stderr
    assert not resumed.exists(), "a stopped run wrote results"
    parts = sorted(x.name for x in tmp_path.glob("run.ckpt*"))
    assert parts == (["run.ckpt"] + [f"run.ckpt.rank{r}" for r in range(1, ranks)] if ranks else ["run.ckpt"]), parts
    p = run(method, resumed, *extra, "--restart", ck, ranks=ranks)
    assert p.returncode == 0, p.stderr
    assert_same_data(whole, resumed)


def test_efit_stopped_by_sigterm_with_periodic_checkpoints_continues_to_the_same_histories(tmp_path):
    """The issue's case: --checkpoint C --checkpoint-every S, SIGTERM (what Slurm sends at the time
    limit), then --restart C."""
    whole, resumed, ck = tmp_path / "whole.h5", tmp_path / "resumed.h5", tmp_path / "c.ckpt"
    args = ["--spacing", "1e-4"]
    p = run("efit", whole, *args)
    assert p.returncode == 0, p.stderr
    proc = subprocess.Popen(command("efit", resumed, *args, "--checkpoint", ck, "--checkpoint-every", 0.2),
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not ck.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)  # the first periodic checkpoint: the run is under way
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal (a very fast machine)")
    assert proc.returncode == 75, err
    assert ck.exists() and not resumed.exists()
    p = run("efit", resumed, *args, "--checkpoint", ck, "--checkpoint-every", 0.2, "--restart", ck)
    assert p.returncode == 0, p.stderr
    assert_same_data(whole, resumed)


def test_sigterm_without_a_checkpoint_stays_an_interruption(tmp_path):
    out = tmp_path / "r.h5"
    proc = subprocess.Popen(command("efit", out, "--spacing", "1e-4"), stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (130, 0), err
    if proc.returncode == 130:
        assert "interrupted; no results written" in err and not out.exists()


@pytest.fixture(scope="module")
def mps_checkpoint(tmp_path_factory):
    d = tmp_path_factory.mktemp("ck")
    p = run("mps", d / "r.h5", "--checkpoint", d / "mps.ckpt", "--stop-at-step", 50)
    assert p.returncode == 75, p.stderr
    return d / "mps.ckpt"


@pytest.mark.parametrize("method,args,says", [
    ("efit", [], "its method is mps, this run's efit"),
    ("mps", ["--spacing", "1e-3"], "its spacing is"),
    ("mps", ["--courant", "0.4"], "its dt is"),
    ("mps", ["--variant", "drp"], "its options is"),
    ("mps", ["--threads", "1"], "its threads is 2, this run's 1"),
])
def test_another_runs_checkpoint_is_refused_naming_what_differs(tmp_path, mps_checkpoint, method, args, says):
    out = tmp_path / "r.h5"
    if "--threads" in args:
        cmd = [str(executable(f"{method}_solver")), str(CI_SCENE), "-o", str(out), "--quiet", "--restart",
               str(mps_checkpoint), *args]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    else:
        p = run(method, out, "--restart", mps_checkpoint, *args)
    assert p.returncode == 2 and says in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not out.exists()


def test_another_scene_a_damaged_and_a_missing_checkpoint_are_refused(tmp_path, mps_checkpoint):
    out = tmp_path / "r.h5"
    cfrp = ROOT / "scenes" / "cfrp_plate_ci.toml"
    p = subprocess.run([str(executable("mps_solver")), str(cfrp), "-o", str(out), "--quiet", "--restart",
                        str(mps_checkpoint)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "another scene" in p.stderr, p.stderr
    damaged = tmp_path / "damaged.ckpt"
    data = bytearray(mps_checkpoint.read_bytes())
    data[len(data) // 2] ^= 0xFF
    damaged.write_bytes(bytes(data))
    truncated = tmp_path / "truncated.ckpt"
    truncated.write_bytes(mps_checkpoint.read_bytes()[:-100])
    for bad, says in ((damaged, "damaged"), (truncated, "damaged"), (tmp_path / "none.ckpt", "cannot read")):
        p = run("mps", out, "--restart", bad)
        assert p.returncode == 2 and says in p.stderr and str(bad) in p.stderr, p.stderr
        assert not out.exists()


@pytest.mark.parametrize("args,says", [
    (["--checkpoint-every", "5"], "--checkpoint-every: needs --checkpoint FILE"),
    (["--stop-at-step", "5"], "--stop-at-step: needs --checkpoint FILE"),
    (["--checkpoint", "c.ckpt", "--checkpoint-every", "0"], "--checkpoint-every: must be a positive"),
    (["--checkpoint", "c.ckpt", "--stop-at-step", "0"], "--stop-at-step: must be >= 1"),
])
def test_bad_checkpoint_arguments_are_refused(tmp_path, args, says):
    p = run("efit", tmp_path / "r.h5", *args)
    assert p.returncode == 2 and says in p.stderr, p.stderr


def test_a_checkpoint_that_cannot_be_written_leaves_the_previous_one_whole(tmp_path, mps_checkpoint):
    """Under a file-size limit below the checkpoint's size the write fails: exit 4 naming the file,
    the previous checkpoint byte for byte as it was, no temporary left."""
    ck = tmp_path / "mps.ckpt"
    ck.write_bytes(mps_checkpoint.read_bytes())
    before = hashlib.sha256(ck.read_bytes()).hexdigest()
    limit = ck.stat().st_size // 2

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    out = tmp_path / "r.h5"
    p = subprocess.run(command("mps", out, "--checkpoint", ck, "--restart", ck, "--stop-at-step", 60),
                       capture_output=True, text=True, timeout=300, preexec_fn=small_files)
    assert p.returncode == 4, p.stderr
    assert str(ck) in p.stderr and "previous checkpoint is kept" in p.stderr, p.stderr
    assert hashlib.sha256(ck.read_bytes()).hexdigest() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["mps.ckpt"], list(tmp_path.iterdir())
