"""Faults of the machine, injected (issue 22): a disk that fills while a solver writes its results
(a small tmpfs, or RLIMIT_FSIZE with SIGXFSZ ignored so that write(2) fails with EFBIG), damaged
cache entries and stored references (truncated, a byte flipped), and a report killed at any point
(SIGINT, SIGKILL of the harness, SIGKILL of a solver) and run again.

What each must give: a solver exits 4 with one line naming the file and the cause and leaves no
file (every rank of a 2-rank FEM run exits); the harness never shows a traceback: a damaged cache
entry is set aside (renamed) with one warning line and recomputed, a damaged stored reference is
refused with one line naming it and the command that rebuilds it; and a report run again after
any interruption ends with the summary of an uninterrupted one (summary_without_timing says which
fields are left out of that comparison and why).

All of it is quick (the CI scenes, shortened where the fault does not need the whole run) except
the report killed at several points in a row, marked slow.
"""
from __future__ import annotations

import fcntl
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from verification.runs import integrity, runner
from verification.truth import reference_build
from verification.runs.runner import METHODS, RunSpec
from verification.tests.conftest import ROOT, executable, results_dir_env

CI_SCENE = ROOT / "scenes" / "steel_plate_ci.toml"
# Long enough for every results file to exceed the small disk (16 to 27 KB); EFIT on a coarser
# grid, its set-up (the power iteration for the stable step) being most of its run.
SHORT = {"mps": ["--end", "2e-6"], "fem": ["--end", "2e-6"], "efit": ["--end", "2e-6", "--spacing", "5e-4"]}
EXIT_CANNOT_WRITE = 4


# --- damage -----------------------------------------------------------------------------------

def truncate(path: Path, keep: float = 0.5) -> None:
    with open(path, "r+b") as f:
        f.truncate(int(path.stat().st_size * keep))


def data_offset(path: Path) -> int:
    """The file offset of the middle of the largest dataset's values (a contiguous dataset, or the
    first chunk of a chunked one): in a solver's file (contiguous, uncompressed) a byte flipped
    there reads back without any HDF5 error, as a different number; only the checksum sees it."""
    found: list[tuple[int, int]] = []

    def visit(_, obj):
        if not isinstance(obj, h5py.Dataset) or obj.id.get_storage_size() == 0:
            return
        if obj.chunks is None:
            found.append((obj.id.get_storage_size(), obj.id.get_offset()))
        else:
            info = obj.id.get_chunk_info(0)
            found.append((info.size, info.byte_offset))
    with h5py.File(path, "r") as f:
        f.visititems(visit)
    size, offset = max(found)
    return offset + size // 2


def flip_byte(path: Path, offset: int | None = None) -> None:
    offset = data_offset(path) if offset is None else offset
    with open(path, "r+b") as f:
        f.seek(offset)
        b = f.read(1)
        f.seek(offset)
        f.write(bytes([b[0] ^ 0xFF]))


DAMAGE = {"truncated": truncate, "byte flipped": flip_byte}


# --- 1. a solver that cannot write its results -------------------------------------------------

@pytest.fixture
def small_disk(tmp_path):
    """An 8 KiB tmpfs (every results file of the CI scene is larger: 16 to 27 KB at --end 2e-6)."""
    mnt = tmp_path / "small_disk"
    mnt.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8k", "tmpfs", str(mnt)], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here (needs root and a mount namespace that allows it): "
                    f"{proc.stderr.strip() or proc.returncode}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _no_fsize_limit_and_sigxfsz_ignored(limit: int):
    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # inherited across exec: write(2) -> EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return pre


def assert_cannot_write(proc, out: Path, cause: str, prog: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == EXIT_CANNOT_WRITE, f"exit {proc.returncode}: {proc.stderr}"
    assert "Traceback" not in proc.stderr and "Segmentation" not in proc.stderr
    assert lines == [f"{prog}: error: cannot write {out}: {cause}; no results written"], lines
    assert not list(out.parent.iterdir()), f"left behind: {list(out.parent.iterdir())}"


@pytest.mark.parametrize("method", METHODS)
def test_full_disk_exits_4_with_one_line_and_leaves_nothing(method, small_disk):
    out = small_disk / "result.h5"
    proc = subprocess.run([str(executable(f"{method}_solver")), str(CI_SCENE), "-o", str(out), "--quiet", *SHORT[method]],
                          capture_output=True, text=True, timeout=300)
    assert_cannot_write(proc, out, os.strerror(28), f"{method}_solver")  # ENOSPC


def test_full_disk_fem_on_two_ranks_every_rank_exits_4(small_disk):
    """Rank 0 writes; the ranks agree on its exit code (SolverDescription::agree_on_exit_code), so
    mpirun returns 4 once both have exited (its --quiet keeps its own banner off)."""
    out = small_disk / "result.h5"
    cmd = RunSpec("fem", str(CI_SCENE), end=2e-6, ranks=2).command(out)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert_cannot_write(proc, out, os.strerror(28), "fem_solver")
    left = [p for p in Path("/proc").glob("[0-9]*") if _cmdline(p).find(str(out)) >= 0]
    assert not left, f"ranks still running: {[_cmdline(p) for p in left]}"


def _cmdline(proc_dir: Path) -> str:
    try:
        return (proc_dir / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


@pytest.mark.parametrize("method", METHODS)
def test_file_size_limit_exits_4_with_one_line_and_leaves_nothing(method, tmp_path):
    """RLIMIT_FSIZE 4 KiB with SIGXFSZ ignored. For the FEM, MPI's start-up keeps its PMIx store in
    a shared-memory file that the limit would stop too (MPI_Init fails before the solver runs):
    PMIX_MCA_gds=hash keeps that store in memory, and an isolated singleton starts no helper
    daemon (whose own writes under the limit it would report)."""
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "result.h5"
    env = os.environ | {"PMIX_MCA_gds": "hash", "OMPI_MCA_ess_singleton_isolated": "1"}
    proc = subprocess.run([str(executable(f"{method}_solver")), str(CI_SCENE), "-o", str(out), "--quiet", *SHORT[method]],
                          capture_output=True, text=True, timeout=300, env=env,
                          preexec_fn=_no_fsize_limit_and_sigxfsz_ignored(4096))
    assert_cannot_write(proc, out, os.strerror(27), f"{method}_solver")  # EFBIG


# --- 2. damaged cache entries ------------------------------------------------------------------

# The quickest real run: MPS on the CI scene for 1 us.
CACHE_SPEC = RunSpec("mps", "scenes/steel_plate_ci.toml", end=1e-6)


@pytest.fixture(scope="module")
def good_entry(tmp_path_factory):
    """One cache entry made by the harness (its .h5, .sha256 and .json), copied into each test's
    own results folder by `cache`."""
    d = tmp_path_factory.mktemp("good_cache")
    with results_dir_env(d):
        r = runner.run(CACHE_SPEC, show_progress=False)
        path = runner.cache_path(CACHE_SPEC)
    return d, path.relative_to(d), r


@pytest.fixture
def cache(tmp_path, monkeypatch, good_entry):
    src, rel, r = good_entry
    dst = tmp_path / "results"
    shutil.copytree(src, dst)
    monkeypatch.setenv("WAVE_RESULTS_DIR", str(dst))
    return dst / rel, r


def test_a_new_entry_has_its_checksum_and_json(cache):
    entry, _ = cache
    assert integrity.check(entry).ok
    assert integrity.sidecar(entry).read_text() == f"{integrity.sha256_of(entry)}  {entry.name}\n"
    assert json.loads(entry.with_suffix(".json").read_text())["method"] == "mps"


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_entry_is_set_aside_named_and_recomputed(damage, cache, capfd):
    entry, first = cache
    DAMAGE[damage](entry)
    damaged = entry.read_bytes()
    again = runner.run(CACHE_SPEC, show_progress=False)
    err = capfd.readouterr().err
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1, err
    assert entry.name in warnings[0] and "set aside as" in warnings[0] and "recomputing" in warnings[0]
    assert "checksum mismatch" in warnings[0]
    assert "Traceback" not in err
    aside = list(entry.parent.glob(entry.name + ".bad-*"))
    assert len(aside) == 1 and aside[0].read_bytes() == damaged  # renamed, not deleted
    assert integrity.check(entry).ok
    for name, tr in first.receivers.items():  # the same run again, bit for bit
        assert np.array_equal(again.receivers[name].u3, tr.u3)


def test_an_entry_without_a_checksum_that_reads_is_trusted_and_its_checksum_recorded(cache, capfd):
    entry, first = cache
    integrity.sidecar(entry).unlink()
    again = runner.run(CACHE_SPEC, show_progress=False)
    err = capfd.readouterr().err
    assert "running" not in err and "warning" not in err, err  # read, not recomputed
    assert integrity.check(entry).ok
    assert np.array_equal(again.receivers["A"].u3, first.receivers["A"].u3)


@pytest.mark.parametrize("damage", DAMAGE)
def test_an_entry_without_a_checksum_that_does_not_read_is_set_aside(damage, cache, capfd):
    entry, _ = cache
    integrity.sidecar(entry).unlink()
    if damage == "byte flipped":
        # Without a checksum only what HDF5 itself checks can be seen: damage its superblock.
        flip_byte(entry, offset=0)
    else:
        DAMAGE[damage](entry)
    runner.run(CACHE_SPEC, show_progress=False)
    err = capfd.readouterr().err
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "unreadable" in warnings[0] and "set aside" in warnings[0], err
    assert integrity.check(entry).ok


def test_an_entry_without_its_json_gets_one(cache):
    """The harness killed between the solver's rename and the .json: the entry is trusted by its
    checksum and its .json written, so it is listed among the cached runs again."""
    entry, _ = cache
    entry.with_suffix(".json").unlink()
    runner.run(CACHE_SPEC, show_progress=False)
    meta = json.loads(entry.with_suffix(".json").read_text())
    assert meta["end"] == CACHE_SPEC.end and "recorded when" in meta["provenance"]["note"]
    assert [s for s, _ in runner.cached_runs("steel_plate_ci")] == [CACHE_SPEC]


def test_a_damaged_entry_is_left_out_of_the_cached_runs_with_one_warning(cache, capfd):
    entry, _ = cache
    flip_byte(entry)
    assert runner.cached_runs("steel_plate_ci") == []
    err = capfd.readouterr().err
    assert err.count("warning") == 1 and "left out of the cached runs" in err, err


def test_a_killed_solvers_temporary_is_removed_before_the_entry_is_computed_again(cache):
    entry, _ = cache
    entry.unlink()
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = entry.with_name(f"{entry.name}.tmp{dead.pid}")
    stale.write_bytes(b"half a file")
    runner.run(CACHE_SPEC, show_progress=False)
    assert not stale.exists() and integrity.check(entry).ok


def test_an_entry_another_process_is_computing_is_waited_for_not_computed_twice(cache, capfd):
    """Another process computes the entry (a solver a killed harness left running holds the entry's
    lock, runner.entry_lock): the harness waits for it and reads its entry rather than run the same
    spec beside it (two renames onto one entry leave the later's bytes under the earlier's checksum)."""
    entry, first = cache
    finished = entry.with_name("finished.h5")
    entry.rename(finished)
    integrity.sidecar(entry).unlink()
    entry.with_suffix(".json").unlink()
    # The other process: it takes the lock, puts the whole file in place after 1.5 s (a rename,
    # as the solvers do) and ends.
    lock = entry.with_name(entry.name + ".lock")
    writer = subprocess.Popen([sys.executable, "-c", "import fcntl, os, sys, time\n"
                               "fd = os.open(sys.argv[3], os.O_RDWR | os.O_CREAT); fcntl.flock(fd, fcntl.LOCK_EX)\n"
                               "print('locked', flush=True); time.sleep(1.5); os.replace(sys.argv[1], sys.argv[2])",
                               str(finished), str(entry), str(lock)], stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline().strip() == "locked"
    try:
        t0 = time.monotonic()
        again = runner.run(CACHE_SPEC, show_progress=False)
        waited = time.monotonic() - t0
    finally:
        writer.wait()
    err = capfd.readouterr().err
    assert "waiting for another process" in err and "running" not in err, err  # read, not recomputed
    assert waited >= 1.0
    assert integrity.check(entry).ok and entry.with_suffix(".json").exists()
    assert np.array_equal(again.receivers["A"].u3, first.receivers["A"].u3)


def test_the_solver_holds_the_entry_lock_after_its_harness_is_killed(tmp_path):
    """The lock is handed on to the solver: with the harness killed (SIGKILL) while the solver runs,
    the entry stays locked until that solver ends."""
    results = tmp_path / "results"
    code = ("from verification.runs import runner; from verification.runs.runner import RunSpec; "
            "runner.run(RunSpec('mps', 'scenes/steel_plate_ci.toml', end=2e-6), show_progress=False)")
    harness = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=os.environ | {"WAVE_RESULTS_DIR": str(results)},
                               stderr=subprocess.DEVNULL)
    solver = hold(wait_for_solver(harness))
    harness.kill()
    harness.wait()
    lock = next((results / "cache" / "steel_plate_ci").glob("*.lock"))
    fd = os.open(lock, os.O_RDWR)
    try:
        with pytest.raises(BlockingIOError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.kill(solver, signal.SIGCONT)
        wait_for_orphans(results)
        # Free once the solver has ended. An exiting process leaves /proc's command line (its memory
        # is released) a moment before its files are closed: allow that moment, not more (a CI run
        # of 2026-12-25 failed here once, in that window).
        deadline = time.monotonic() + 5.0
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
    finally:
        os.close(fd)


# --- 2b. damaged stored references --------------------------------------------------------------

REF_SCENE = "steel_plate_ci"
REBUILD = f"./suite reference build --scene {REF_SCENE}"


def test_every_stored_reference_matches_its_recorded_checksum():
    files = sorted((ROOT / "verification" / "references").glob("*.h5"))
    assert files
    for f in files:
        # A stored reference committed without its checksum (built before checksums, or added by
        # hand): record it from the committed bytes and commit it beside the file.
        assert integrity.check(f).status == "ok", (
            f"{f.name}: {integrity.check(f)}; if it is the committed file, record its checksum with: "
            f"cd verification/references && sha256sum {f.name} > {f.name}.sha256")


@pytest.fixture
def references(tmp_path, monkeypatch):
    d = tmp_path / "references"
    d.mkdir()
    src = ROOT / "verification" / "references" / f"{REF_SCENE}.h5"
    shutil.copy2(src, d)
    shutil.copy2(integrity.sidecar(src), d)
    monkeypatch.setenv("WAVE_REFERENCE_DIR", str(d))
    return d / src.name


def suite(*args, env=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "verification", *args], cwd=ROOT, capture_output=True, text=True,
                          env=env or os.environ.copy(), timeout=timeout)


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_stored_reference_is_refused_with_one_line_and_the_rebuild_command(damage, references):
    DAMAGE[damage](references)
    with pytest.raises(reference_build.ReferenceMissing) as e:
        reference_build.load(REF_SCENE)
    msg = str(e.value)
    assert "\n" not in msg and references.name in msg and "damaged" in msg and msg.endswith(REBUILD), msg
    proc = suite("reference", "show", "--scene", REF_SCENE)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [f"reference show: {msg}"], proc.stderr


def test_the_report_names_a_damaged_reference_without_a_traceback(references, tmp_path):
    flip_byte(references)
    proc = suite("report", "--ci", "--scene", REF_SCENE, "--quiet", "--out", str(tmp_path / "report"),
                 env=os.environ | {"WAVE_RESULTS_DIR": str(tmp_path / "results")})
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    notes = [line for line in proc.stderr.splitlines() if line.startswith("[report] note:")]
    assert len(notes) == 1 and references.name in notes[0] and notes[0].endswith(REBUILD), proc.stderr


def test_a_stored_reference_without_a_checksum_is_checked_in_full_and_recorded(references, capfd):
    integrity.sidecar(references).unlink()
    stored, _ = reference_build.load(REF_SCENE)
    assert stored.scene == REF_SCENE and integrity.check(references).ok
    assert "now recorded" in capfd.readouterr().err
    integrity.sidecar(references).unlink()
    truncate(references)
    with pytest.raises(reference_build.ReferenceMissing, match="unreadable reference file"):
        reference_build.load(REF_SCENE)


# --- 3. a report interrupted and run again ------------------------------------------------------

REPORT_SCENE = "steel_plate_ci"  # one CI scene keeps these quick; the slow test runs both
TIMING_KEYS = {"wall_time_s", "setup_time_s", "stepping_time_s", "report_wall_time_s", "report_computing_time_s",
               "report_analysis_time_s", "harness_wall_s",
               "cost_per_step_rel", "cost_per_step_s", "generated"}


def summary_without_timing(summary: dict, results: Path) -> dict:
    """The summary less what differs between two runs of the same report on the same files
    because it is measured, not computed: the date (`generated`), every wall time (`wall_time_s`,
    `setup_time_s`, `stepping_time_s`, `report_wall_time_s` and its split `report_computing_time_s`,
    `report_analysis_time_s`) and what is derived from wall times
    alone (`cost_per_step_s`, `cost_per_step_rel`; `time_to_error`, which picks the fastest run; and the `finding`
    sentences, which quote wall times); and the results folder in the cached runs' paths
    (`run_files`: each test has a folder of its own). Every error, spacing, step, count, note and
    warning stays: the solvers are deterministic, so those must be equal bit for bit."""
    summary = json.loads(json.dumps(summary).replace(str(results), "<results>"))

    def strip(v):
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items()
                    if k not in TIMING_KEYS and k not in ("time_to_error", "finding")}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v
    return strip(summary)


def report_cmd(out: Path, scenes=(REPORT_SCENE,)) -> list[str]:
    cmd = [sys.executable, "-m", "verification", "report", "--ci", "--quiet", "--out", str(out)]
    for s in scenes:
        cmd += ["--scene", s]
    return cmd


def run_report(results: Path, out: Path, scenes=(REPORT_SCENE,)) -> subprocess.CompletedProcess:
    return subprocess.run(report_cmd(out, scenes), cwd=ROOT, capture_output=True, text=True, timeout=1200,
                          env=os.environ | {"WAVE_RESULTS_DIR": str(results)})


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, ci_report_run):
    """The report on one CI scene, not interrupted, on a copy of the cache of conftest's CI report
    (which started from an empty one): its summary and its cache."""
    base = tmp_path_factory.mktemp("uninterrupted")
    shutil.copytree(ci_report_run[0], base / "results")
    proc = run_report(base / "results", base / "report")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return summary_without_timing(json.loads((base / "report" / "summary.json").read_text()), base / "results"), \
        base / "results"


def _sigint_as_at_a_terminal():
    # A test run started in the background (`cmd &` in a script) inherits SIGINT ignored, and Python
    # then never raises KeyboardInterrupt: give the report the disposition a terminal's job has.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_report(results: Path, out: Path, scenes=(REPORT_SCENE,)) -> subprocess.Popen:
    # A session of its own, as a shell's job: SIGINT to the group is what Ctrl-C sends.
    return subprocess.Popen(report_cmd(out, scenes), cwd=ROOT, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            text=True, env=os.environ | {"WAVE_RESULTS_DIR": str(results)}, start_new_session=True,
                            preexec_fn=_sigint_as_at_a_terminal)


def wait_for_solver(p: subprocess.Popen, timeout: float = 300) -> int:
    """The pid of a solver the report started (a child of the harness), once there is one."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert p.poll() is None, f"the report ended before a solver started: {(p.stderr.read() if p.stderr else '')[-2000:]}"
        for child in _children(p.pid):
            cmd = _cmdline(Path(f"/proc/{child}"))
            if "_solver" in cmd and " -o " in cmd:  # a run (not a --describe)
                return child
        time.sleep(0.005)
    raise AssertionError("no solver started")


def hold(pid: int) -> int:
    """Stops the solver (SIGSTOP) where it is: EFIT's CI run now takes well under a second, so a
    signal sent some time after it started may miss it. SIGKILL ends it stopped; SIGCONT lets it go on."""
    os.kill(pid, signal.SIGSTOP)
    return pid


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def wait_for_orphans(results: Path, timeout: float = 300) -> None:
    """A harness killed by SIGKILL leaves its solver running: wait for it (it finishes its run and
    renames its file into the cache, which the rerun must cope with too)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not [p for p in Path("/proc").glob("[0-9]*") if str(results) in _cmdline(p) and "_solver" in _cmdline(p)]:
            return
        time.sleep(0.2)
    raise AssertionError("an orphaned solver did not finish")


def fresh_cache(tmp_path: Path, uninterrupted_results: Path) -> Path:
    """A copy of the uninterrupted report's cache less its EFIT and FEM runs, so the next report
    must run solvers again (the slowest first: EFIT) and the test can stop it in the middle."""
    results = tmp_path / "results"
    shutil.copytree(uninterrupted_results, results)
    for f in (results / "cache" / REPORT_SCENE).iterdir():
        if f.name.startswith(("efit_", "fem_")):
            f.unlink()
    return results


def differences(got, want, path: str = "") -> list[str]:
    """Where two summaries differ, as 'path: got != want' lines (the assertion's message: a failure
    names the fields, not just the first keys of two long dicts)."""
    if isinstance(got, dict) and isinstance(want, dict):
        out = [f"{path}.{k}: only in {'got' if k in got else 'want'}" for k in sorted(set(got) ^ set(want))]
        for k in sorted(set(got) & set(want)):
            out += differences(got[k], want[k], f"{path}.{k}")
        return out
    if isinstance(got, list) and isinstance(want, list) and len(got) == len(want):
        return [d for i, (a, b) in enumerate(zip(got, want)) for d in differences(a, b, f"{path}[{i}]")]
    return [] if got == want else [f"{path}: {str(got)[:200]} != {str(want)[:200]}"]


def assert_same_summary(results: Path, out: Path, expected: dict) -> None:
    proc = run_report(results, out)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    got = summary_without_timing(json.loads((out / "summary.json").read_text()), results)
    assert got == expected, "\n".join(differences(got, expected)[:30]) + "\n" + proc.stderr[-2000:]


def test_sigint_during_a_solver_run_then_again_gives_the_same_summary(uninterrupted, tmp_path):
    expected, base = uninterrupted
    results, out = fresh_cache(tmp_path, base), tmp_path / "report"
    p = start_report(results, out)
    solver = hold(wait_for_solver(p))
    os.killpg(p.pid, signal.SIGINT)
    os.kill(solver, signal.SIGCONT)  # it takes the signal in its run, however short that run is
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("suite report: interrupted"), err
    assert not list(results.rglob("*.tmp[0-9]*")), "a temporary left behind"
    assert_same_summary(results, out, expected)


def test_sigkill_of_the_harness_then_again_gives_the_same_summary(uninterrupted, tmp_path):
    """The harness killed while its solver runs: the solver, orphaned, goes on, and here it is held
    (SIGSTOP) until 3 s into the next report, so that it is still writing when that report reaches
    the same entry (the next report must wait for it, not run the same spec beside it)."""
    expected, base = uninterrupted
    results, out = fresh_cache(tmp_path, base), tmp_path / "report"
    p = start_report(results, out)
    orphan = hold(wait_for_solver(p))
    p.kill()
    p.communicate(timeout=60)
    resume = threading.Timer(3.0, os.kill, (orphan, signal.SIGCONT))
    resume.start()
    try:
        assert_same_summary(results, out, expected)
    finally:
        resume.join()
        wait_for_orphans(results)


def test_sigkill_of_a_solver_is_named_and_the_next_report_gives_the_same_summary(uninterrupted, tmp_path):
    expected, base = uninterrupted
    results, out = fresh_cache(tmp_path, base), tmp_path / "report"
    p = start_report(results, out)
    solver = hold(wait_for_solver(p))
    os.kill(solver, signal.SIGKILL)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 1 and "Traceback" not in err, err[-3000:]
    assert re.search(r"did not run: .*exit -9", err), err[-3000:]
    assert_same_summary(results, out, expected)


def test_the_report_with_a_truncated_cache_entry_warns_once_and_gives_the_same_summary(uninterrupted, tmp_path):
    """The issue's case: `truncate -s 20000` on a cached MPS run, then the report again."""
    expected, base = uninterrupted
    results, out = tmp_path / "results", tmp_path / "report"
    shutil.copytree(base, results)
    # the seed's run (the report's other MPS entries, drp/face, are its variants')
    entry = min((results / "cache" / REPORT_SCENE).glob("mps_*.h5"),
                key=lambda p: len(json.loads(p.with_suffix(".json").read_text())["extra"]))
    os.truncate(entry, 20000)
    proc = run_report(results, out)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    warnings = [line for line in proc.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and entry.name in warnings[0] and "recomputing" in warnings[0], proc.stderr
    assert list(entry.parent.glob(entry.name + ".bad-*"))
    assert summary_without_timing(json.loads((out / "summary.json").read_text()), results) == expected


def test_sigint_while_the_report_is_drawn_then_again_gives_the_same_summary(uninterrupted, tmp_path):
    """Every run cached: the interruption falls in the analysis, the figures or the page."""
    expected, base = uninterrupted
    results, out = tmp_path / "results", tmp_path / "report"
    shutil.copytree(base, results)
    p = start_report(results, out)
    time.sleep(4.0)
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    # The signal falls where it falls: before the page is written it interrupts (130, the one line),
    # after it the finished command stands (0). Never death by the signal (-2) nor a traceback.
    assert p.returncode in (0, 130) and "Traceback" not in err, (p.returncode, err[-3000:])
    if p.returncode == 130:
        assert err.strip().splitlines()[-1].startswith("suite report: interrupted"), err[-3000:]
    else:
        assert (out / "summary.json").is_file(), err[-3000:]
    assert_same_summary(results, out, expected)


def test_sigint_once_the_report_is_written_leaves_it_a_success(uninterrupted, tmp_path):
    """Every run cached, the signal sent the moment the report says it wrote the page: it falls in
    the interpreter's shutdown, where Python no longer raises KeyboardInterrupt (CI once saw the
    report die by the signal there, -2). The page is written: the exit is 0, or 130 if the signal
    still fell in the last lines of the command; never death by the signal, never a traceback."""
    _, base = uninterrupted
    results, out = tmp_path / "results", tmp_path / "report"
    shutil.copytree(base, results)
    p = start_report(results, out)
    lines = []
    for line in p.stderr:
        lines.append(line)
        if line.startswith("[report] wrote"):
            os.killpg(p.pid, signal.SIGINT)
            break
    _, err = p.communicate(timeout=60)
    err = "".join(lines) + err
    assert p.returncode in (0, 130) and "Traceback" not in err, (p.returncode, err[-3000:])
    assert (out / "summary.json").is_file()


@pytest.mark.slow
def test_report_killed_at_many_points_then_again_gives_the_same_summary(tmp_path):
    """Both CI scenes from an empty cache, the harness killed (SIGKILL, or SIGINT to its group)
    every few seconds until one run finishes on its own; then the summary of an uninterrupted
    report on a cache of its own."""
    scenes = ("steel_plate_ci", "cfrp_plate_ci")
    ref = run_report(tmp_path / "ref_results", tmp_path / "ref_report", scenes)
    assert ref.returncode == 0, ref.stderr[-3000:]
    results, out = tmp_path / "results", tmp_path / "report"
    for attempt in range(40):
        p = start_report(results, out, scenes)
        time.sleep(3.0 + 1.7 * (attempt % 4))
        if p.poll() is not None:
            break
        if attempt % 2:
            p.kill()
        else:
            os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=120)
        assert "Traceback" not in err, err[-3000:]
        wait_for_orphans(results)
    proc = run_report(results, out, scenes)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads((out / "summary.json").read_text())
    want = json.loads((tmp_path / "ref_report" / "summary.json").read_text())
    assert summary_without_timing(got, results) == summary_without_timing(want, tmp_path / "ref_results")


def test_the_report_on_a_full_disk_exits_4_with_one_line_naming_the_file(uninterrupted, small_disk, tmp_path):
    """The harness's own writes (figures, summary.json, index.html) on a full disk: one line naming
    the file and the cause, exit 4 as the solvers', no traceback and no half-written file."""
    _, base = uninterrupted
    results = tmp_path / "results"
    shutil.copytree(base, results)
    proc = run_report(results, small_disk / "report")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == EXIT_CANNOT_WRITE and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    m = re.fullmatch(rf"suite report: error: ({re.escape(str(small_disk))}/report/\S+): {os.strerror(28)}", lines[-1])
    assert m, lines
    assert not Path(m.group(1)).exists(), "the file that could not be written was left behind"
