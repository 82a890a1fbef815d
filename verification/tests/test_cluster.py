"""The Slurm executor against a real Slurm (marker `cluster`; `pytest verification/tests -m cluster`):
a one-node cluster on this machine (conftest.slurm_cluster), a small convergence study and a FEM
level run on two ranks (srun) stopped at a step as a time limit would stop it, resubmitted from its
checkpoint; every result equal to the local executor's bit for bit."""
import numpy as np
import pytest

from verification import convergence
from verification.runs import config, integrity, runner
from verification.runs.executors import LocalExecutor, SlurmExecutor
from verification.analysis.results import read_results

pytestmark = pytest.mark.cluster
SCENE = "scenes/steel_plate_ci.toml"


def _same(a, b):
    assert sorted(a.receivers) == sorted(b.receivers)
    for name in a.receivers:
        ta, tb = a.receivers[name], b.receivers[name]
        for field in ("t", "u1", "u3"):
            x, y = np.asarray(getattr(ta, field)), np.asarray(getattr(tb, field))
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), (name, field)
    assert (a.energy is None) == (b.energy is None)
    for key in (a.energy or {}):
        assert np.asarray(a.energy[key]).tobytes() == np.asarray(b.energy[key]).tobytes(), key
    assert len(a.snapshots) == len(b.snapshots)
    for sa, sb in zip(a.snapshots, b.snapshots):
        assert sa.u1.tobytes() == sb.u1.tobytes() and sa.u3.tobytes() == sb.u3.tobytes()


def _in(monkeypatch, tmp_path, name):
    d = tmp_path / name
    monkeypatch.setenv("WAVE_RESULTS_DIR", str(d))
    return d


def test_convergence_study_on_slurm_equals_local(slurm_cluster, tmp_path, monkeypatch):
    h = config.scene_spacing(SCENE, "efit")
    spacings = [2 * h, h]
    variants = convergence.parse_variants([])
    _in(monkeypatch, tmp_path, "local")
    local = convergence.study(SCENE, "efit", spacings, variants, threads=1, quiet=True, executor=LocalExecutor())
    local_runs = [read_results(runner.cache_path(runner.RunSpec("efit", SCENE, spacing=s))) for s in spacings]
    _in(monkeypatch, tmp_path, "slurm")
    ex = SlurmExecutor(time_limit="5:00", poll_s=0.5)
    on_slurm = convergence.study(SCENE, "efit", spacings, variants, threads=1, quiet=True, executor=ex)
    assert len(ex.submissions) == 2 and all(rc == 0 for _, _, rc in ex.submissions)
    for s, lr in zip(spacings, local_runs):
        path = runner.cache_path(runner.RunSpec("efit", SCENE, spacing=s))
        assert path.exists() and path.with_suffix(".json").exists()
        _same(read_results(path), lr)
    for a, b in zip(local["rows"], on_slurm["rows"]):
        assert a["errors"] == b["errors"] and a["steps"] == b["steps"]
    assert local["observed_order_A"] == on_slurm["observed_order_A"]


def test_level_run_resubmitted_from_its_checkpoint_equals_local(slurm_cluster, tmp_path, monkeypatch):
    spec = config.level_specs(SCENE, "fem")[0]       # the coarsest reference level, on its ranks
    assert spec.ranks == config.FEM_RANKS
    _in(monkeypatch, tmp_path, "local")
    local = runner.run(spec, threads=spec.ranks, show_progress=False, keyed="numerics")
    _in(monkeypatch, tmp_path, "slurm")
    # The first submission stops at step 40 as Slurm's SIGTERM at a time limit would (exit 75, a
    # checkpoint written); the executor submits it again with --restart.
    ex = SlurmExecutor(time_limit="5:00", poll_s=0.5, stop_at_step=40)
    got = runner.run(spec, threads=spec.ranks, show_progress=False, keyed="numerics", executor=ex)
    assert [rc for _, _, rc in ex.submissions] == [75, 0]
    out = runner.cache_path(spec, keyed="numerics")
    assert integrity.check(out).ok                                   # recorded with its checksum
    _same(got, local)
    _same(read_results(out), local)
    assert not list(SlurmExecutor.job_dir(out).glob("run.ckpt*"))   # collected: checkpoint removed


def test_failed_job_is_reported_with_its_log_tail(slurm_cluster, tmp_path, monkeypatch):
    _in(monkeypatch, tmp_path, "slurm")
    spec = runner.RunSpec("efit", SCENE, extra=("--no-such-option",))
    with pytest.raises(runner.SolverFailed) as e:
        runner.run(spec, threads=1, show_progress=False, executor=SlurmExecutor(time_limit="2:00", poll_s=0.5))
    msg = str(e.value)
    assert "slurm job" in msg and "log.txt" in msg and "[job] solver exit" in msg
    assert not runner.cache_path(spec).exists()


def test_sigterm_from_slurm_checkpoints_and_resubmits(slurm_cluster, tmp_path, monkeypatch):
    """What Slurm does at a time limit (SIGTERM to every process of the job, the batch shell
    included), done by hand with `scancel --full --signal=TERM` while the run is under way: the
    solver writes its checkpoint and exits 75, the script records it, the executor submits again
    with --restart, and the results equal the local run's bit for bit."""
    import subprocess
    import threading
    import time
    h = config.scene_spacing(SCENE, "efit")
    spec = runner.RunSpec("efit", SCENE, spacing=h / 4)
    _in(monkeypatch, tmp_path, "local")
    t0 = time.monotonic()
    local = runner.run(spec, threads=1, show_progress=False)
    local_s = time.monotonic() - t0
    _in(monkeypatch, tmp_path, "slurm")
    ex = SlurmExecutor(time_limit="5:00", poll_s=0.2, checkpoint_every=3600)
    signalled = []

    def signal_first_job():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not signalled:
            if ex.submissions:
                return
            q = subprocess.run(["squeue", "-h", "-t", "RUNNING", "-o", "%i"], capture_output=True, text=True)
            ids = q.stdout.split()
            if ids:
                time.sleep(min(1.0, local_s / 4))
                subprocess.run(["scancel", "--full", "--signal=TERM", ids[0]], check=True)
                signalled.append(ids[0])
            time.sleep(0.1)

    th = threading.Thread(target=signal_first_job)
    th.start()
    try:
        got = runner.run(spec, threads=1, show_progress=False, executor=ex)
    finally:
        th.join()
    assert signalled, "no running job seen"
    assert [rc for _, _, rc in ex.submissions] == [75, 0], ex.submissions
    _same(got, local)


def test_a_refused_leftover_checkpoint_is_set_aside(slurm_cluster, tmp_path, monkeypatch):
    """A checkpoint in the job folder that the solver refuses (here: not a checkpoint at all, as
    an earlier harness with another build could leave one) costs one submission: it is set aside
    and the run made from the start, equal to the local run."""
    spec = runner.RunSpec("efit", SCENE)
    _in(monkeypatch, tmp_path, "local")
    local = runner.run(spec, threads=1, show_progress=False)
    _in(monkeypatch, tmp_path, "slurm")
    jd = SlurmExecutor.job_dir(runner.cache_path(spec))
    jd.mkdir(parents=True)
    (jd / "run.ckpt").write_bytes(b"not a checkpoint")
    ex = SlurmExecutor(time_limit="2:00", poll_s=0.5)
    got = runner.run(spec, threads=1, show_progress=False, executor=ex)
    assert [rc for _, _, rc in ex.submissions] == [2, 0]
    assert list(jd.glob("refused*.ckpt"))
    _same(got, local)


def test_a_real_time_limit_ends_the_job_and_the_run_is_resubmitted(slurm_cluster, tmp_path, monkeypatch):
    """The issue's case with Slurm's own clock: --time=1 (a minute, Slurm's least) on an EFIT run of
    about two minutes here; at the limit Slurm sends SIGTERM, the solver writes its checkpoint and
    exits 75 (state TIMEOUT), the executor submits it again with --restart, and the results equal
    the local run's bit for bit. About 5 minutes (the local run included)."""
    spec = runner.RunSpec("efit", SCENE, spacing=config.scene_spacing(SCENE, "efit") / 10)
    _in(monkeypatch, tmp_path, "local")
    local = runner.run(spec, threads=2, show_progress=False, keyed="numerics")
    _in(monkeypatch, tmp_path, "slurm")
    ex = SlurmExecutor(time_limit="1", checkpoint_every=20.0, poll_s=1.0)
    got = runner.run(spec, threads=2, show_progress=False, keyed="numerics", executor=ex)
    states = [(state, rc) for _, state, rc in ex.submissions]
    # The first job ended at the limit with its checkpoint written; the last one's solver finished
    # (exit 0; Slurm may still call a job TIMEOUT that ended in its last seconds). A job killed
    # before its solver could write (exit unknown) resumes from the last periodic checkpoint.
    assert len(states) >= 2 and states[0] == ("TIMEOUT", 75) and states[-1][1] == 0, states
    _same(got, local)
    out = runner.cache_path(spec, keyed="numerics")
    assert integrity.check(out).ok and not list(SlurmExecutor.job_dir(out).glob("run.ckpt*"))
