"""The reference store (verification/store.py). Tier: harness unit (exact: a stored run must be the
solver's own results file, value for value, and must be taken only under its own cache key)."""
import json

import numpy as np
import pytest

from verification import runner, store
from verification.results import read_results
from verification.runner import RunSpec


@pytest.fixture()
def dirs(tmp_path, monkeypatch):
    monkeypatch.setenv("WAVE_RESULTS_DIR", str(tmp_path / "results"))
    monkeypatch.setenv("WAVE_STORE_DIR", str(tmp_path / "store"))
    monkeypatch.delenv("WAVE_NO_STORE", raising=False)
    return tmp_path


def _same(a, b):
    assert a.attrs == b.attrs
    assert list(a.receivers) == list(b.receivers)
    for n in a.receivers:
        for c in ("t", "u1", "u3"):
            np.testing.assert_array_equal(getattr(a.receivers[n], c), getattr(b.receivers[n], c))
    assert len(a.snapshots) == len(b.snapshots)
    for s, t in zip(a.snapshots, b.snapshots):
        assert s.t == t.t
        np.testing.assert_array_equal(s.u1, t.u1)
        np.testing.assert_array_equal(s.u3, t.u3)


def test_put_and_fetch_give_the_solvers_file_under_its_key_only(dirs):
    scene = dirs / "scene.toml"
    scene.write_text((runner.ROOT / "scenes/steel_plate_ci.toml").read_text())
    spec = RunSpec("efit", str(scene), end=2e-6)
    computed = runner.run(spec, show_progress=False)
    stored = store.put(spec)
    assert stored is not None and stored.exists()
    meta = json.loads(stored.with_suffix(".json").read_text())
    assert meta["provenance"]["solver_version"] == runner.solver_version("efit")
    assert "efit_solver" in meta["provenance"]["command"]
    _same(read_results(stored), computed)
    # Storing it again keeps the entry as it is: its provenance is the run's, not the latest put's.
    before = stored.with_suffix(".json").read_text()
    (runner.cache_path(spec).with_suffix(".json")).write_text("{}")
    assert store.put(spec) == stored and stored.with_suffix(".json").read_text() == before

    # An empty cache takes the stored file (the solver is not run: its results would carry another
    # wall time) and says where it came from.
    cached = runner.cache_path(spec)
    for f in cached.parent.glob("*"):
        f.unlink()
    fetched = runner.run(spec, show_progress=False)
    _same(fetched, computed)
    assert json.loads(cached.with_suffix(".json").read_text())["from_store"]["wall_time_s"] == \
        computed.attrs["wall_time_s"]
    # and the cache lists it among the scene's runs (the speed-against-error plot reads those)
    assert [s for s, _ in runner.cached_runs(spec.scene_name())] == [spec]

    # Another setting, or another scene text, has another key: the store is passed over.
    assert store.fetch(RunSpec("efit", str(scene), end=1e-6), dirs / "x.h5") is None
    scene.write_text(scene.read_text() + "\n# a comment changes the scene text, so the key\n")
    assert store.fetch(spec, dirs / "y.h5") is None
    assert not (dirs / "x.h5").exists() and not (dirs / "y.h5").exists()


def test_no_store_recomputes(dirs, monkeypatch):
    spec = RunSpec("efit", "scenes/steel_plate_ci.toml", end=1e-6)
    runner.run(spec, show_progress=False)
    assert store.put(spec) is not None
    monkeypatch.setenv("WAVE_NO_STORE", "1")
    assert store.fetch(spec, dirs / "z.h5") is None
