"""A one-node Slurm cluster on this machine, for the `cluster` tests (and by hand:
`/usr/bin/python3 -m verification.tests.slurm_cluster` starts one and prints its SLURM_CONF).

Installs Debian's slurm-wlm and munge when missing (as root), writes slurm.conf for this host
(`slurmd -C`: its CPUs and memory) with every state, spool, log and pid file in a temporary folder,
creates the munge key when absent, starts munged (as the munge user, on its own socket), slurmctld
and slurmd in the foreground as children of this process, and stop() ends exactly those three (and
cancels the jobs of this cluster first). Root, no systemd: SlurmUser=root,
ProctrackType=proctrack/linuxproc, TaskPlugin=task/none, SelectType=select/cons_tres, no accounting
(the executor reads job states from scontrol and exit codes from its job folders)."""
from __future__ import annotations

import os
import pwd
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

PACKAGES = ("slurm-wlm", "munge")


def _installed(pkg: str) -> bool:
    r = subprocess.run(["dpkg-query", "-W", "-f=${Status}", pkg], capture_output=True, text=True)
    return "ok installed" in r.stdout


def ensure_packages() -> None:
    missing = [p for p in PACKAGES if not _installed(p)]
    if not missing:
        return
    if os.geteuid() != 0:
        raise RuntimeError(f"missing Debian packages {missing}: apt-get install -y --no-install-recommends "
                           + " ".join(missing))
    env = os.environ | {"DEBIAN_FRONTEND": "noninteractive"}
    r = subprocess.run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", *missing], env=env,
                       capture_output=True, text=True)
    if r.returncode != 0:
        subprocess.run(["apt-get", "update", "-qq"], env=env, check=True, capture_output=True)
        subprocess.run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", *missing], env=env,
                       check=True, capture_output=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node_line() -> str:
    """`slurmd -C`'s description of this machine (its NodeName is the hostname)."""
    out = subprocess.run(["slurmd", "-C"], capture_output=True, text=True, check=True).stdout
    line = next(s for s in out.splitlines() if s.startswith("NodeName="))
    fields = [f for f in line.split() if not f.startswith("RealMemory=")]
    mem = next((int(f.split("=")[1]) for f in line.split() if f.startswith("RealMemory=")), 1024)
    # Leave some memory for the machine: slurmd refuses to register with more than it has.
    return " ".join(fields + [f"RealMemory={max(256, int(mem * 0.9))}", "State=UNKNOWN"])


class LocalCluster:
    def __init__(self):
        self.dir: Path | None = None
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self.env: dict[str, str] = {}

    def start(self, timeout_s: float = 60.0) -> "LocalCluster":
        ensure_packages()
        # In /tmp (sticky) and 0755: munged checks that the user munge can reach its socket's folder.
        self.dir = Path(tempfile.mkdtemp(prefix="wave-slurm-", dir="/tmp"))
        self.dir.chmod(0o755)
        d = self.dir
        for sub in ("state", "spool", "log", "munge"):
            (d / sub).mkdir()
        munge_user = pwd.getpwnam("munge")
        os.chown(d / "munge", munge_user.pw_uid, munge_user.pw_gid)
        (d / "munge").chmod(0o755)
        key = Path("/etc/munge/munge.key")
        if not key.exists():
            subprocess.run(["mungekey", "--create", "--keyfile", str(key)], check=True, capture_output=True)
            os.chown(key, munge_user.pw_uid, munge_user.pw_gid)
            key.chmod(0o400)
        sock = d / "munge" / "munge.socket"
        host = socket.gethostname()
        conf = d / "slurm.conf"
        conf.write_text("\n".join([
            "ClusterName=wavetest", f"SlurmctldHost={host}", "SlurmUser=root", "SlurmdUser=root",
            f"SlurmctldPort={_free_port()}", f"SlurmdPort={_free_port()}",
            "AuthType=auth/munge", "CredType=cred/munge", f"AuthInfo=socket={sock}",
            f"StateSaveLocation={d / 'state'}", f"SlurmdSpoolDir={d / 'spool'}",
            f"SlurmctldPidFile={d / 'slurmctld.pid'}", f"SlurmdPidFile={d / 'slurmd.pid'}",
            f"SlurmctldLogFile={d / 'log' / 'slurmctld.log'}", f"SlurmdLogFile={d / 'log' / 'slurmd.log'}",
            "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none",
            "SelectType=select/cons_tres", "SelectTypeParameters=CR_Core",
            "SchedulerType=sched/builtin", "MpiDefault=none",
            "JobAcctGatherType=jobacct_gather/none", "AccountingStorageType=accounting_storage/none",
            "ReturnToService=2", "KillWait=10", "OverTimeLimit=0", "MinJobAge=600",
            "SlurmctldTimeout=30", "SlurmdTimeout=30", "InactiveLimit=0",
            _node_line(), f"PartitionName=wave Nodes={host} Default=YES MaxTime=INFINITE State=UP", ""]))
        self.env = {"SLURM_CONF": str(conf)}
        env = os.environ | self.env
        self._spawn("munged", ["munged", "--foreground", "--force",
                               f"--socket={sock}", f"--pid-file={d / 'munge' / 'munged.pid'}",
                               f"--log-file={d / 'munge' / 'munged.log'}",
                               f"--seed-file={d / 'munge' / 'munged.seed'}"], env, user="munge")
        self._until(lambda: sock.exists(), timeout_s, "munged's socket")
        self._spawn("slurmctld", ["slurmctld", "-D", "-i", "-f", str(conf)], env)
        self._spawn("slurmd", ["slurmd", "-D", "-f", str(conf)], env)
        self._until(self._node_idle, timeout_s, "the node to be idle")
        return self

    def _spawn(self, name: str, cmd: list[str], env, user: str | None = None) -> None:
        with open(self.dir / "log" / f"{name}.out", "w") as log:
            as_user = {"user": user, "group": user, "extra_groups": []} if user else {}
            self.procs.append((name, subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                                      start_new_session=True, **as_user)))

    def _node_idle(self) -> bool:
        r = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, env=os.environ | self.env)
        return r.returncode == 0 and r.stdout.strip().startswith("idle")

    def _until(self, ok, timeout_s: float, what: str) -> None:
        t0 = time.monotonic()
        while not ok():
            for name, p in self.procs:
                if p.poll() is not None:
                    raise RuntimeError(f"{name} exited ({p.returncode}) waiting for {what}; logs in {self.dir}/log")
            if time.monotonic() - t0 > timeout_s:
                raise RuntimeError(f"timed out waiting for {what}; logs in {self.dir}/log")
            time.sleep(0.5)

    def stop(self) -> None:
        """Cancel this cluster's jobs, then end the daemons this object started (by their pids,
        newest first), SIGTERM then SIGKILL after 20 s; the temporary folder is removed."""
        env = os.environ | self.env
        if self.procs:
            subprocess.run(["scancel", "--full", "--partition=wave"], env=env, capture_output=True)
            time.sleep(1)
        for name, p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        self.procs = []
        if self.dir is not None:
            shutil.rmtree(self.dir, ignore_errors=True)
            self.dir = None


if __name__ == "__main__":
    import signal

    def _stop(signum, frame):
        raise KeyboardInterrupt

    # Ctrl-C, or SIGTERM/SIGINT by its pid (a background job of a script ignores SIGINT): the
    # daemons it started are stopped either way.
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    c = LocalCluster()
    try:
        c.start()
        print(f"export SLURM_CONF={c.env['SLURM_CONF']}   # Ctrl-C (or kill {os.getpid()}) stops the cluster",
              flush=True)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        c.stop()
