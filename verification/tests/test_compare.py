"""`./suite compare`: results made anywhere against the scene's best truth (verification/compare.py,
verification/analysis/readers.py).

Tiers: the worked example (SPECFEM2D's own output against the exact solution) is cross-method
(~1e-3, measured 3.4e-4 at A); a file against the very truth it was written from, and the observed
order of synthetic errors, are kernel identities (round-off); the rest are harness units (bad input:
one line, exit 2, nothing written, the previous output kept)."""
from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from verification.tests.conftest import ROOT, edited_scene, results_dir_env

PEER = Path(os.environ.get("WAVE_PEERS_DIR", ROOT.parent / "shared" / "peers")) / "specfem2d_steel_traction"
FRAME = ["--frame", "u1=-BXX,u3=+BXZ", "--time-shift", "6e-7"]   # the peer's README


def compare(args, results: Path, check: bool = True, subprocess_: bool = False):
    """The compare command on `args` with its exact solutions cached in `results`: in this process
    (its stdout, stderr and exit code captured), or as `python3 -m verification compare`."""
    argv = ["compare", *map(str, args)]
    if subprocess_:
        env = os.environ | {"WAVE_RESULTS_DIR": str(results)}
        proc = subprocess.run([sys.executable, "-m", "verification", *argv], cwd=ROOT, capture_output=True,
                              text=True, timeout=600, env=env)
    else:
        from verification import cli
        out, err = io.StringIO(), io.StringIO()
        with results_dir_env(results), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli.main(argv)
        proc = subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="module")
def peer(tmp_path_factory):
    """The worked example, run once: (results folder with the scene's exact solution, output folder)."""
    if not PEER.is_dir():
        pytest.skip(f"{PEER}: the peer's files are not on this machine")
    base = tmp_path_factory.mktemp("compare")
    compare(["--scene", PEER / "scene.toml", PEER, *FRAME, "--out", base / "out"], base / "results",
            subprocess_=True)
    return base / "results", base / "out"


def exact_traces(results: Path):
    from verification.truth import exact
    path = exact.cached_exact_path(PEER / "scene.toml", results)
    return exact.read_exact(path)


# Cross-method: SPECFEM2D (spectral elements, 0.25 mm, NGLL 5) against the exact Lamb solution.
def test_specfem2d_against_the_exact_solution(peer):
    _, out = peer
    s = json.loads((out / "summary.json").read_text())
    assert s["truth"]["A"]["kind"] == "exact" and s["truth"]["C"]["kind"] == "exact"
    assert "B" in s["absent"] and "bottom face" in s["absent"]["B"]
    (row,) = s["inputs"]
    for rec in ("A", "C"):
        e = row["errors"][rec]
        assert e["rel_l2"] < 1e-3, (rec, e["rel_l2"])
        assert abs(e["shift_s"]) < 1e-10
    assert s["warnings"] == [] and row["warnings"] == []
    for f in ("index.html", "errors.csv", "traces.png"):
        assert (out / f).stat().st_size > 0
    header, *rows = (out / "errors.csv").read_text().splitlines()
    assert header.startswith("label,receiver,truth,window_end_s,rel_l2") and len(rows) == 2


# Harness unit: a wrong frame mapping is visible, not silent.
@pytest.mark.parametrize("args, expect", [
    ([], ("sign looks flipped", "time axis looks shifted")),         # SPECFEM2D's geometry alone, no shift
    (["--frame", "u1=-BXX,u3=+BXZ"], ("time axis looks shifted",)),  # the right signs, the shift forgotten
    (["--frame", "u1=+BXX,u3=-BXZ", "--time-shift", "6e-7"], ("u3 at A correlates at -1.00",)),
])
def test_a_wrong_frame_mapping_is_said(peer, tmp_path, args, expect):
    results, _ = peer
    proc = compare(["--scene", PEER / "scene.toml", PEER, *args, "--out", tmp_path / "out"], results)
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    for text in expect:
        assert any(text in w for w in s["warnings"]), (text, s["warnings"])
        assert text in proc.stderr
    assert s["inputs"][0]["errors"]["A"]["rel_l2"] > 0.5


def write_csv(folder: Path, traces: dict, shift: float = 0.0, drop: tuple = ()) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, tr in traces.items():
        if name in drop:
            continue
        rows = "\n".join(f"{t!r},{a!r},{b!r}" for t, a, b in zip(tr.t - shift, tr.u1, tr.u3))
        (folder / f"{name}.csv").write_text(f"# written by test_compare\nt,u1,u3\n{rows}\n")
    return folder


# Kernel identity: the truth read back through each reader scores zero.
def test_the_truth_itself_scores_zero_through_every_reader(peer, tmp_path):
    results, _ = peer
    ex = exact_traces(results)
    csv_dir = write_csv(tmp_path / "csv", ex.run.receivers)
    shifted = write_csv(tmp_path / "shifted", ex.run.receivers, shift=1e-6)
    compare(["--scene", PEER / "scene.toml", ex.run.path, csv_dir, str(tmp_path / "csv" / "{receiver}.csv"),
             "--out", tmp_path / "out"], results)
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert len(s["inputs"]) == 3
    for row in s["inputs"]:
        for rec in ("A", "C"):
            assert row["errors"][rec]["rel_l2"] == 0.0, (row["label"], rec)
    # a copy whose axis starts 1 µs early is put back by --time-shift
    compare(["--scene", PEER / "scene.toml", shifted, "--time-shift", "1e-6", "--out", tmp_path / "out2"], results)
    s = json.loads((tmp_path / "out2" / "summary.json").read_text())
    assert s["inputs"][0]["errors"]["A"]["rel_l2"] < 1e-12


# Kernel identity: errors that go as h^2 give the observed order 2 from files at three spacings.
def test_files_at_several_spacings_give_the_observed_order(peer, tmp_path):
    results, _ = peer
    ex = exact_traces(results)
    files = []
    for h in (4e-4, 2e-4, 1e-4):
        bent = {}
        for name, tr in ex.run.receivers.items():
            from verification.analysis.results import Trace
            bent[name] = Trace(tr.t, tr.u1 + (h / 1e-3) ** 2 * np.roll(tr.u1, 40),
                               tr.u3 + (h / 1e-3) ** 2 * np.roll(tr.u3, 40))
        files.append(write_csv(tmp_path / f"h{h:g}", bent))
    compare(["--scene", PEER / "scene.toml", *files, "--spacings", "4e-4,2e-4,1e-4", "--wall-times", "1,8,64",
             "--labels", "coarse,mid,fine", "--out", tmp_path / "out"], results)
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [r["label"] for r in s["inputs"]] == ["coarse", "mid", "fine"]
    for rec in ("A", "C"):
        assert s["orders"]["csv"][rec] == pytest.approx(2.0, abs=1e-6)
    assert (tmp_path / "out" / "speed_error.png").stat().st_size > 0


# Harness units: bad input is one line naming what is wrong, exit 2, nothing written, the previous
# output kept.
def bad_cases(ex, tmp_path):
    short = {n: type(tr)(tr.t[: len(tr.t) // 3], tr.u1[: len(tr.t) // 3], tr.u3[: len(tr.t) // 3])
             for n, tr in ex.run.receivers.items()}
    garbled = tmp_path / "garbled"
    write_csv(garbled, ex.run.receivers)
    lines = (garbled / "A.csv").read_text().splitlines()
    lines[5] = "1e-9,zero,0"
    (garbled / "A.csv").write_text("\n".join(lines) + "\n")
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not a results file")
    half_h5 = tmp_path / "half.h5"
    half_h5.write_bytes(ex.run.path.read_bytes()[:4096])
    scene = PEER / "scene.toml"
    return {
        "missing receiver": ([write_csv(tmp_path / "noC", ex.run.receivers, drop=("C",))],
                             "receiver C missing"),
        "short time axis": ([write_csv(tmp_path / "short", short)], "not the window"),
        "not a number": ([garbled], "A.csv:6: not a number"),
        "unreadable file": ([junk], "junk.h5: not an HDF5 results file"),
        "truncated HDF5": ([half_h5], "half.h5: unreadable HDF5 file"),
        "no such file": ([tmp_path / "nowhere"], "nowhere: no such file or folder"),
        "one SPECFEM2D file": ([PEER / "AA.A.BXZ.semd"], "give the folder of the SPECFEM2D seismograms"),
        "bad frame": ([PEER, "--frame", "u1=-BXX"], "--frame: 'u1=-BXX' must give both u1 and u3"),
        "spacings count": ([PEER, "--spacings", "1e-4,2e-4"], "--spacings: 2 values for 1 files"),
        "unknown scene": ([PEER, "--scene", "no_such_scene"], "--scene: no scene named or at 'no_such_scene'"),
    }, scene


def test_bad_input_is_one_line_and_exit_2_and_keeps_the_previous_output(peer, tmp_path):
    results, good = peer
    ex = exact_traces(results)
    out = tmp_path / "out"
    compare(["--scene", PEER / "scene.toml", PEER, *FRAME, "--out", out], results)
    before = (out / "summary.json").read_bytes()
    cases, scene = bad_cases(ex, tmp_path)
    for what, (args, message) in cases.items():
        scene_args = [] if "--scene" in args else ["--scene", scene]
        proc = compare([*scene_args, *args, "--out", out], results, check=False)
        assert proc.returncode == 2, (what, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("compare: ") and message in lines[0], (what, lines)
        assert (out / "summary.json").read_bytes() == before, what
        assert sorted(p.name for p in tmp_path.iterdir() if ".part" in p.name or ".old" in p.name) == []


# Harness unit: a scene the suite has no truth for says which command builds one.
def test_a_scene_without_a_truth_names_the_command_that_builds_one(peer, tmp_path):
    results, _ = peer
    scene = edited_scene(ROOT / "scenes" / "cfrp_plate_ci.toml", tmp_path, **{'name = "cfrp_plate_ci"':
                                                                              'name = "my_cfrp"'})
    proc = compare(["--scene", scene, PEER, *FRAME, "--out", tmp_path / "out"], results, check=False)
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert "my_cfrp: nothing to compare with" in line and "not isotropic" in line
    assert f"./suite reference build --scene {scene}" in line
    assert not (tmp_path / "out").exists()


# Harness unit: --methods scores the suite's own solvers beside the files, from the cache (the CI
# report's runs: nothing is computed here).
def test_the_suites_own_solvers_are_scored_beside_the_files(ci_report_run, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(ci_report_run[0], results)
    from verification.truth import exact
    ex = exact.read_exact(exact.cached_exact(ROOT / "scenes" / "steel_plate_traction_ci.toml", results))
    from verification.truth.reference_file import read_reference, reference_path
    stored = read_reference(reference_path("steel_plate_traction_ci"))
    files = write_csv(tmp_path / "csv", ex.run.receivers | {"B": stored.reference.receivers["B"]})
    proc = compare(["--scene", "steel_plate_traction_ci", files, "--methods", "efit,fem", "--quiet",
                    "--out", tmp_path / "out"], results)
    assert "running" not in proc.stderr, proc.stderr
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    labels = [r["label"] for r in s["inputs"]]
    assert labels == ["csv", "suite efit", "suite fem"], labels
    assert s["truth"]["B"]["kind"] == "reference" and s["truth"]["A"]["kind"] == "exact"
    assert s["inputs"][0]["errors"]["A"]["rel_l2"] == 0.0 and s["inputs"][0]["errors"]["B"]["rel_l2"] == 0.0
    for row in s["inputs"][1:]:
        assert 0 < row["errors"]["A"]["rel_l2"] < 0.2 and row["wall_time_s"] > 0
