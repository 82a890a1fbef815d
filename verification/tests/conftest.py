import contextlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def edited_scene(src: Path, tmp_path: Path, **changes) -> Path:
    """A copy of the scene file `src` as tmp_path/scene.toml with each text `old` replaced by `new`
    (each must be there)."""
    text = src.read_text()
    for old, new in changes.items():
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / "scene.toml"
    p.write_text(text)
    return p


@contextlib.contextmanager
def results_dir_env(path: Path):
    """WAVE_RESULTS_DIR set to `path` in this process for the block, restored after it."""
    old = os.environ.get("WAVE_RESULTS_DIR")
    os.environ["WAVE_RESULTS_DIR"] = str(path)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("WAVE_RESULTS_DIR")
        else:
            os.environ["WAVE_RESULTS_DIR"] = old


def build_dir() -> Path:
    b = Path(os.environ.get("WAVE_BUILD_DIR", "build"))
    return b if b.is_absolute() else ROOT / b


def executable(name: str) -> Path:
    p = build_dir() / "bin" / name
    if not p.exists():
        pytest.fail(f"{p} is not built: run ./suite build (or ./suite test, which builds)")
    return p


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: full-resolution runs, not in CI (./suite test skips them)")
    config.addinivalue_line("markers", "cluster: runs through a real one-node Slurm started on this machine "
                                       "(installs slurm-wlm and munge; not in ./suite test: pytest -m cluster)")


def pytest_collection_modifyitems(config, items):
    """`cluster` tests run only when the marker expression names them (-m cluster): a plain pytest
    run, and ./suite test's `-m "not slow"`, skip them (they start daemons and install packages)."""
    if "cluster" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="starts a Slurm cluster: select with -m cluster")
    for item in items:
        if "cluster" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def slurm_cluster():
    """A one-node Slurm on localhost (verification/tests/slurm_cluster.py) for the session: its
    SLURM_CONF in the environment while it runs; exactly the daemons it started stopped after."""
    from verification.tests.slurm_cluster import LocalCluster
    cluster = LocalCluster()
    try:
        cluster.start()
        old = os.environ.get("SLURM_CONF")
        os.environ.update(cluster.env)
        yield cluster
    finally:
        cluster.stop()
        if "old" in locals():
            if old is None:
                os.environ.pop("SLURM_CONF", None)
            else:
                os.environ["SLURM_CONF"] = old


@pytest.fixture(scope="session")
def ci_report_run(tmp_path_factory):
    """`report --ci` on the CI scenes from an empty cache of its own, once a session: (its results
    folder, its report folder). The browser's tests read the report; the fault tests start from a
    copy of its cache (the solvers are deterministic: a report on that copy gives the summary of one
    from an empty cache)."""
    base = tmp_path_factory.mktemp("ci_report")
    proc = subprocess.run([sys.executable, "-m", "verification", "report", "--ci", "--quiet", "--out",
                           str(base / "report")], cwd=ROOT, capture_output=True, text=True, timeout=1800,
                          env=os.environ | {"WAVE_RESULTS_DIR": str(base / "results")})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return base / "results", base / "report"
