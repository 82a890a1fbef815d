"""The reference as data (verification/truth/reference_file.py, reference_build.py): the stored file, its
staleness by numerics version, what the report recomputes, and the uncertainty criterion.

Tiers (verification/analysis/tiers.py): the file round trip is exact; the stored summary against its
recomputation from the stored levels, and a rerun level against its stored self, are regression
tier (REGRESSION); the rest are harness units."""
import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from verification.analysis import tiers
from verification.page import report
from verification.runs import config, runner
from verification.truth import reference_build
from verification.truth.reference_file import (Level, ReferenceFileError, StoredReference, read_reference,
                                         reference_path, write_reference)
from verification.analysis.results import RunResults, Snapshot, Trace
from verification.runs.runner import RunSpec

CI_SCENES = list(config.CI_REPORT_SCENES)


def _run(h: float, seed: int) -> RunResults:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1e-5, 101)
    rec = {n: Trace(t, rng.standard_normal(101), rng.standard_normal(101)) for n in ("A", "B")}
    snaps = [Snapshot(2e-6, rng.standard_normal((3, 4)), rng.standard_normal((3, 4)))]
    attrs = {"method": "fem", "spacing": h, "dt": 1e-7, "n_steps": 100, "wall_time_s": 1.5, "degree": 4,
             "numerics_version": 1, "version": "x", "richardson_spacings": [3e-4, 2e-4, 1e-4], "scene_toml": "s"}
    return RunResults(Path(f"/x/{h}.h5"), attrs, rec, np.arange(4.0), np.arange(3.0), snaps, None)


def test_round_trip_is_exact(tmp_path):
    levels = {"reference": [Level(RunSpec("fem", "scenes/x.toml", spacing=h, extra=("--mirror-x1",), ranks=2),
                                  _run(h, i), {"host": "h", "wall_time_s": 1.5}) for i, h in enumerate((3e-4, 2e-4, 1e-4))]}
    ref = _run(1e-4, 9)
    stored = StoredReference(path=tmp_path / "s.h5", scene="s", scene_toml="s", end=1e-5, reference=ref,
                             crosscheck=None, extrapolations={"reference": {"order": 2.0}}, levels=levels,
                             numerics_versions={"fem": 1}, built={"commit": "c"}, summary={"u": {"A": 0.1}})
    back = read_reference(write_reference(tmp_path / "s.h5", stored))
    assert back.numerics_versions == {"fem": 1} and back.summary == {"u": {"A": 0.1}}
    assert back.reference.attrs["richardson_spacings"] == [3e-4, 2e-4, 1e-4]
    for a, b in [(back.reference, ref)] + [(x.run, y.run) for x, y in zip(back.levels["reference"], levels["reference"])]:
        for n in b.receivers:
            for c in ("t", "u1", "u3"):
                np.testing.assert_array_equal(getattr(a.receivers[n], c), getattr(b.receivers[n], c))
    np.testing.assert_array_equal(back.reference.snapshots[0].u3, ref.snapshots[0].u3)
    assert [lv.spec for lv in back.levels["reference"]] == [lv.spec for lv in levels["reference"]]
    # the finest level carries its snapshots (stored once, with the reference)
    assert back.levels["reference"][-1].run.snapshots and not back.levels["reference"][0].run.snapshots
    assert not list(tmp_path.glob("*.part*"))  # written atomically


def test_unreadable_file_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(ReferenceFileError, match="bad.h5") as e:
        read_reference(bad)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("scene", CI_SCENES)
def test_stale_by_raised_numerics_version(scene, monkeypatch):
    stored, stale = reference_build.load(scene)
    assert stale == [], "the committed CI reference must be current (./suite reference build --ci)"
    monkeypatch.setitem(runner._descriptions, "efit", {**runner.describe("efit"),
                                                       "numerics_version": stored.numerics_versions["efit"] + 1})
    _, stale = reference_build.load(scene)
    assert len(stale) == 1 and stale[0].startswith("efit")
    with pytest.raises(reference_build.ReferenceMissing, match="--strict"):
        reference_build.load(scene, strict=True)


def test_missing_reference_names_the_build_command(monkeypatch, tmp_path):
    monkeypatch.setenv("WAVE_REFERENCE_DIR", str(tmp_path))
    with pytest.raises(reference_build.ReferenceMissing, match="./suite reference build --scene steel_plate_ci"):
        reference_build.load("steel_plate_ci")


def test_level_cache_keys_ignore_sources_and_follow_numerics_version(monkeypatch):
    """A comment edited in common/ changes the source hash and nothing else the harness sees."""
    spec = config.level_specs(config.CI_REPORT_SCENES["steel_plate_ci"], "fem")[-1]
    level, scene = runner.cache_key(spec, keyed="numerics"), runner.cache_key(spec)
    monkeypatch.setitem(runner._source_hashes, "fem", "an-edited-comment")
    assert runner.cache_key(spec, keyed="numerics") == level and runner.cache_key(spec) != scene
    monkeypatch.setitem(runner._descriptions, "fem", {**runner.describe("fem"),
                                                      "numerics_version": runner.numerics_version("fem") + 1})
    assert runner.cache_key(spec, keyed="numerics") != level


def test_report_after_a_source_edit_runs_no_reference_level(monkeypatch, tmp_path, ci_report_run):
    """Every solver's source hash changed (what an edited comment in common/ does): the report
    recomputes the three scene runs and no reference level, and the reference is not stale. (The
    scene's exact solution, which no solver source keys, is copied from the session's CI report.)"""
    monkeypatch.setenv("WAVE_RESULTS_DIR", str(tmp_path / "results"))
    shutil.copytree(ci_report_run[0] / "exact", tmp_path / "results" / "exact")
    for m in runner.METHODS:
        monkeypatch.setitem(runner._source_hashes, m, runner.solver_version(m) + "-edited")
    started = []

    def spy(spec, **kw):
        started.append(spec)
        return runner.run(spec, **kw)

    monkeypatch.setattr(report, "run", spy)
    name, scene_file = "steel_plate_ci", config.CI_REPORT_SCENES["steel_plate_ci"]

    def progress(spec, label):
        return spy(spec, show_progress=False)

    notes = []
    summary, headline, _ = report.build_scene(name, scene_file, tmp_path, notes, progress)
    # the report's own runs (the three methods, the headline's MPS variant) and the homogeneity
    # check's copy of each at 1/100 of the amplitude: no reference level among them
    own = report.report_specs(name, scene_file)
    assert sorted((s.method, s.extra) for s in started if "_amplitude_" not in s.scene) == \
        sorted((s.method, s.extra) for s in own.values())
    assert sorted((s.method, s.extra) for s in started if "_amplitude_" in s.scene) == \
        sorted((s.method, s.extra) for s in own.values())
    assert {s.method for s in started} == set(runner.METHODS)
    assert all(s.spacing is None and "--mirror-x1" not in s.extra for s in started)
    assert not (tmp_path / "results" / "levels").exists()
    assert summary["reference"]["stale"] is False and notes == []
    assert '<table class="headline">' in report.render_part("headline", headline)
    # A raised numerics version: the same report marks the reference stale at its top (a warning,
    # not a failure) and still uses it; no level run either, and the scene runs come from the cache.
    monkeypatch.setitem(runner._descriptions, "fem", {**runner.describe("fem"),
                                                      "numerics_version": runner.numerics_version("fem") + 1})
    started.clear()
    warnings = []
    summary, headline, _ = report.build_scene(name, scene_file, tmp_path, notes, progress, warnings=warnings)
    assert summary["reference"]["stale"] is True and summary["reference"]["stale_reasons"][0].startswith("fem")
    assert len(warnings) == 1 and "stale" in warnings[0] and notes == []
    assert "<b>stale</b>" in report.render_part("headline", headline)
    assert not (tmp_path / "results" / "levels").exists()


@pytest.mark.parametrize("scene", CI_SCENES)
def test_stored_summary_is_what_the_analysis_computes(scene):
    """Regression tier: the committed file's figures from its own stored levels, recomputed."""
    stored, _ = reference_build.load(scene)
    table = config.scene_table(config.CI_REPORT_SCENES[scene])
    a = reference_build.analyse(table, [lv.run for lv in stored.levels["reference"]],
                                [lv.run for lv in stored.levels["crosscheck"]], stored.end)
    for rec, u in stored.summary["uncertainty"].items():
        for k, v in u.items():
            if isinstance(v, float) and math.isfinite(v):
                assert a.summary["uncertainty"][rec][k] == pytest.approx(v, rel=tiers.REGRESSION), (rec, k)
    for rec, tr in stored.reference.receivers.items():
        np.testing.assert_allclose(a.reference.receivers[rec].u3, tr.u3, rtol=0,
                                   atol=tiers.REGRESSION * np.abs(tr.u3).max())


@pytest.mark.parametrize("scene", CI_SCENES + list(config.REPORT_SCENES))
def test_uncertainty_is_the_larger_of_the_two_figures(scene):
    stored, _ = reference_build.load(scene)
    for rec, u in stored.summary["uncertainty"].items():
        assert u["rel_l2"] == max(u["rel_l2_crosscheck_band"], u["rel_l2_self"])
        assert u["rel_l2_self"] == max(u["rel_l2_self_last_difference"], u["rel_l2_self_finest"] or 0.0)
        # the band's part of the gap is a part of the full-band gap (Parseval)
        assert u["rel_l2_crosscheck_band"] <= u["rel_l2_full_band_gap"] * (1 + tiers.KERNEL)
        assert 0 < u["crosscheck_band_hz"] < 100e6


@pytest.mark.parametrize("scene", CI_SCENES)
def test_verify_reruns_the_coarsest_levels_at_the_regression_tier(scene):
    assert reference_build.verify(scene)


@pytest.mark.slow
@pytest.mark.parametrize("scene", list(config.REPORT_SCENES))
def test_verify_seed_plates(scene):
    _, stale = reference_build.load(scene)
    if stale:
        # steel_plate's EFIT levels are numerics version 1 (their dt differs by one step from version
        # 2's: verification/references/README.md); a rerun differs by design until they are rebuilt.
        pytest.xfail(f"{scene}: stale ({'; '.join(stale)}); rebuild with ./suite reference build --scene {scene}")
    assert reference_build.verify(scene)


def test_estimates_scale_from_a_known_run():
    spec = RunSpec("efit", "scenes/steel_plate.toml", spacing=1e-5, courant=1.0)
    known = [(dataclasses.replace(spec, spacing=2e-5), 100.0), (RunSpec("fem", "scenes/steel_plate.toml"), 5.0)]
    est, how = reference_build.estimate_seconds(spec, "scenes/steel_plate.toml", known)
    assert est == pytest.approx(800.0) and "scaled" in how
    assert reference_build.estimate_seconds(RunSpec("mps", "scenes/steel_plate.toml"), "scenes/steel_plate.toml",
                                            known) is None


def test_committed_references_name_their_provenance():
    for scene in (*config.REPORT_SCENES, *config.CI_REPORT_SCENES):
        path = reference_path(scene)
        stored = read_reference(path)
        for kind, levels in stored.levels.items():
            assert len(levels) == 3, (scene, kind)
            for lv in levels:
                for k in ("command", "commit", "host", "date", "wall_time_s", "numerics_version"):
                    assert k in lv.provenance, (scene, kind, k)
        json.dumps(stored.summary)


def test_convergence_without_a_stored_reference_names_the_command(tmp_path):
    """A study of a scene with no stored reference starts no run: one line, the command, exit 2."""
    import subprocess
    import sys
    env = dict(__import__("os").environ, WAVE_RESULTS_DIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-m", "verification", "convergence", "--scene", "scenes/block_ricker_ci.toml",
                           "--method", "mps", "--spacings", "1e-3"], cwd=runner.ROOT, capture_output=True,
                          text=True, env=env)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().count("\n") == 0
    assert "./suite reference build --scene scenes/block_ricker_ci.toml" in proc.stderr
    assert not list(tmp_path.iterdir())
