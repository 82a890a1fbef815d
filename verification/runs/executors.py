"""Where a solver run is executed: on this machine (the default) or as a Slurm job.

runner.run() asks an executor to produce the results file of a spec at the cache path and then
checks, reads and records it exactly as before; an executor only has to put a whole results file
at that path or say why it could not (exit code, one-line message).

* LocalExecutor: the solver as a subprocess of the harness (today's behaviour, unchanged).
* SlurmExecutor: each run is a batch job (`sbatch --parsable`), the FEM's ranks started by `srun`.
  The job's folder (results/slurm/<cache entry>/) holds the batch script, the job's log, the exit
  code the script records, the checkpoint and the results file the solver writes. The solver runs
  with `--checkpoint <job folder>/run.ckpt --checkpoint-every N`; a job stopped at its time limit
  (Slurm's SIGTERM: the solver writes its checkpoint and exits 75; or the job state TIMEOUT) is
  submitted again with `--restart`. Only a job whose recorded exit code is 0 and whose results file
  is there has its file moved (one rename, same file system) to the cache path; anything else is a
  failure reported with the tail of the job's log, and nothing it wrote is taken as a result.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXIT_CHECKPOINTED = 75          # the solvers' exit after SIGTERM with --checkpoint (README)
EXIT_BAD_RESTART = 2            # --restart refused the checkpoint (another run's, or damaged)
TERMINAL_STATES = {"COMPLETED", "FAILED", "TIMEOUT", "CANCELLED", "NODE_FAIL", "OUT_OF_MEMORY",
                   "PREEMPTED", "BOOT_FAIL", "DEADLINE"}


class LocalExecutor:
    """Runs the solver here. keep_fds: file descriptors the solver inherits (the cache entry's lock,
    runner.entry_lock: held until the solver ends, even if the harness is killed first)."""
    name = "local"

    def __init__(self, keep_fds: tuple[int, ...] = ()):
        self.keep_fds = tuple(keep_fds)

    def execute(self, spec, out: Path, threads: int | None, show_progress: bool) -> tuple[int, str]:
        proc = subprocess.run(spec.command(out, threads=threads, quiet=not show_progress),
                              stdout=subprocess.DEVNULL, stderr=None if show_progress else subprocess.PIPE,
                              text=True, pass_fds=self.keep_fds)
        msg = (proc.stderr or "").strip().splitlines()
        return proc.returncode, (msg[-1] if msg else "see the output above")


class SlurmExecutor:
    """Runs each spec as a Slurm job and waits for it (see the module docstring).

    time_limit: sbatch --time (default WAVE_SLURM_TIME_LIMIT or 24:00:00); checkpoint_every:
    seconds of wall time between checkpoints; max_submissions: how often a run that reached its
    time limit is submitted again before it counts as failed. stop_at_step (tests only, or
    WAVE_SLURM_STOP_AT_STEP): the first submission stops at that step as a time limit would, so a
    test sees a resubmission without waiting for Slurm's one-minute minimum --time."""
    name = "slurm"
    concurrent = True  # runner.run_all submits the runs together, a thread waiting for each job

    def __init__(self, time_limit: str | None = None, checkpoint_every: float = 600.0,
                 max_submissions: int = 20, poll_s: float = 1.0, stop_at_step: int | None = None,
                 partition: str | None = None, log_tail: int = 15, max_jobs: int | None = None):
        self.time_limit = time_limit or os.environ.get("WAVE_SLURM_TIME_LIMIT", "24:00:00")
        self.checkpoint_every = checkpoint_every
        self.max_submissions = max_submissions
        self.poll_s = poll_s
        env_stop = os.environ.get("WAVE_SLURM_STOP_AT_STEP")
        self.stop_at_step = stop_at_step if stop_at_step is not None else (int(env_stop) if env_stop else None)
        self.partition = partition or os.environ.get("WAVE_SLURM_PARTITION")
        self.log_tail = log_tail
        # Jobs in the queue at once (WAVE_SLURM_MAX_JOBS, default 64): Slurm schedules them.
        self.max_jobs = max_jobs or int(os.environ.get("WAVE_SLURM_MAX_JOBS", "64"))
        self.submissions: list[tuple[str, str, int | None]] = []   # (job id, state, exit code): for tests
        if shutil.which("sbatch") is None:
            raise SystemExit("--executor slurm: sbatch is not on PATH (install slurm-client, or run on a login node)")

    # --- the job ---------------------------------------------------------------------------

    @staticmethod
    def job_dir(out: Path) -> Path:
        """results/slurm/<cache|levels>/<scene>/<entry>/ for the cache entry results/<kind>/<scene>/<entry>.h5
        (beside the cache: the final rename stays on one file system)."""
        scene_dir = out.parent
        return scene_dir.parent.parent / "slurm" / scene_dir.parent.name / scene_dir.name / out.stem

    def _solver_command(self, spec, result: Path, ckpt: Path, threads: int | None, restart: bool,
                        first: bool) -> list[str]:
        cmd = spec.command(result, threads=threads, quiet=True)
        if spec.ranks > 1:
            # spec.command starts the ranks with mpirun; under Slurm they are the job's tasks.
            cmd = ["srun", "--mpi=pmix", "--ntasks", str(spec.ranks), "--kill-on-bad-exit=1"] \
                + cmd[cmd.index("-np") + 2:]
        cmd += ["--checkpoint", str(ckpt), "--checkpoint-every", f"{self.checkpoint_every:g}"]
        if restart:
            cmd += ["--restart", str(ckpt)]
        if first and self.stop_at_step is not None:
            cmd += ["--stop-at-step", str(self.stop_at_step)]
        return cmd

    def _script(self, spec, jd: Path, cmd: list[str], threads: int | None) -> str:
        per_task = max(1, (threads or 1) // spec.ranks)
        lines = ["#!/bin/bash",
                 f"#SBATCH --job-name=wave-{spec.method}-{jd.name[-8:]}",
                 f"#SBATCH --output={jd / 'log.txt'}",
                 "#SBATCH --open-mode=append",
                 f"#SBATCH --time={self.time_limit}",
                 f"#SBATCH --ntasks={spec.ranks}",
                 f"#SBATCH --cpus-per-task={per_task}"]
        if self.partition:
            lines.append(f"#SBATCH --partition={self.partition}")
        lines += ["# Written by verification/runs/executors.py: one submission of one solver run.",
                  # At the time limit Slurm sends SIGTERM to every process of the job: the solver
                  # writes its checkpoint and exits 75; the shell only notes it and records the code.
                  "trap 'echo \"[job] SIGTERM (time limit)\"' TERM",
                  f"cd {shlex.quote(str(ROOT))}",
                  'echo "[job] $SLURM_JOB_ID on $(hostname) at $(date -u +%FT%TZ)"',
                  " ".join(shlex.quote(c) for c in cmd) + " &",
                  "pid=$!",
                  # wait returns early when the trap runs: wait again for the solver's own exit code.
                  'while :; do wait "$pid"; rc=$?; kill -0 "$pid" 2>/dev/null || break; done',
                  'echo "[job] solver exit $rc"',
                  f'echo "$rc" > {shlex.quote(str(jd))}/exit.$SLURM_JOB_ID.part && '
                  f'mv {shlex.quote(str(jd))}/exit.$SLURM_JOB_ID.part {shlex.quote(str(jd))}/exit.$SLURM_JOB_ID',
                  'exit "$rc"', ""]
        return "\n".join(lines)

    def _submit(self, script: Path) -> str:
        proc = subprocess.run(["sbatch", "--parsable", str(script)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"sbatch {script}: exit {proc.returncode}: {proc.stderr.strip()}")
        return proc.stdout.strip().split(";")[0]

    @staticmethod
    def job_state(job_id: str) -> str | None:
        """The job's state from scontrol (None once Slurm has forgotten it: then the exit file
        the script wrote decides)."""
        proc = subprocess.run(["scontrol", "show", "job", "-o", job_id], capture_output=True, text=True)
        if proc.returncode != 0:
            return None
        for field in proc.stdout.split():
            if field.startswith("JobState="):
                return field.split("=", 1)[1]
        return None

    def _wait(self, job_id: str, jd: Path) -> str:
        exit_file = jd / f"exit.{job_id}"
        while True:
            state = self.job_state(job_id)
            if state in TERMINAL_STATES:
                return state
            if state is None:
                return "COMPLETED" if exit_file.exists() else "UNKNOWN"
            time.sleep(self.poll_s)

    def _log_tail(self, jd: Path) -> str:
        log = jd / "log.txt"
        try:
            lines = log.read_text(errors="replace").splitlines()[-self.log_tail:]
        except OSError:
            return f"(no log at {log})"
        return f"the end of {log}:\n" + "\n".join("    " + s for s in lines)

    def execute(self, spec, out: Path, threads: int | None, show_progress: bool) -> tuple[int, str]:
        jd = self.job_dir(out)
        jd.mkdir(parents=True, exist_ok=True)
        result, ckpt = jd / "result.h5", jd / "run.ckpt"
        # A results file left by an earlier job that was not collected is never trusted.
        for stale in [result, *jd.glob("result.h5.tmp*"), *jd.glob("result.xdmf*")]:
            stale.unlink(missing_ok=True)
        restart = ckpt.exists()
        for n in range(self.max_submissions):
            cmd = self._solver_command(spec, result, ckpt, threads, restart, first=(n == 0 and not restart))
            script = jd / f"submit{n}.sh"
            script.write_text(self._script(spec, jd, cmd, threads))
            job_id = self._submit(script)
            if show_progress:
                print(f"[slurm] job {job_id}: {spec.describe()}" + (" (restart)" if restart else ""),
                      file=sys.stderr, flush=True)
            state = self._wait(job_id, jd)
            exit_file = jd / f"exit.{job_id}"
            try:
                rc = int(exit_file.read_text().strip())
            except (OSError, ValueError):
                rc = None
            self.submissions.append((job_id, state, rc))
            if rc == 0 and result.exists():
                result.replace(out)         # one rename: the cache path holds a whole file or none
                xdmf = result.with_suffix(".xdmf")
                if xdmf.exists():
                    xdmf.replace(out.with_suffix(".xdmf"))
                for f in jd.glob("run.ckpt*"):
                    f.unlink()
                return 0, ""
            if (rc == EXIT_CHECKPOINTED or state == "TIMEOUT") and ckpt.exists():
                if show_progress:
                    print(f"[slurm] job {job_id} stopped ({state}, exit {rc}): resubmitting from its checkpoint",
                          file=sys.stderr, flush=True)
                restart = True
                continue
            if rc == EXIT_BAD_RESTART and restart and n == 0:
                # A checkpoint left by an earlier harness that this run refuses (another build's
                # numerics, other threads): set it aside and run from the start.
                for f in jd.glob("run.ckpt*"):
                    f.replace(f.with_name(f.name.replace("run.ckpt", f"refused{job_id}.ckpt")))
                restart = False
                continue
            why = f"slurm job {job_id} ended {state}" + (f" with exit {rc}" if rc is not None else "")
            if rc == 0:
                why += " but left no results file"
            return (rc if rc not in (None, 0) else 1), f"{why}; {self._log_tail(jd)}"
        return 1, f"still not finished after {self.max_submissions} submissions; {self._log_tail(jd)}"


def make(name: str | None):
    """The executor named on the command line (None or "local": the local pool)."""
    if name in (None, "local"):
        return LocalExecutor()
    if name == "slurm":
        return SlurmExecutor()
    raise SystemExit(f"--executor: 'local' or 'slurm', not {name!r}")


def add_argument(p) -> None:
    p.add_argument("--executor", choices=("local", "slurm"), default="local",
                   help="where the solver runs go: this machine (default) or Slurm jobs (sbatch; the FEM's "
                        "ranks through srun; resubmitted from their checkpoint at a time limit)")
