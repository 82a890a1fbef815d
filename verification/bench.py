"""`./suite bench`: the three solvers' kernel benchmarks (Google Benchmark) and the STREAM-like triad
they each measure in the same process, gathered into results/bench.json (contract §5).

Each benchmark reports, as counters, its update rate, the bytes and flops it counts per update and
the triad bandwidth of its own run. The bound of a solver is the tighter of
bandwidth / bytes-per-update and peak-flops / flops-per-update; `ratio` = rate / bound. The peak is
an assumption, stated in the file: cores x clock x flops per cycle (32 with AVX-512 and two FMA
units, 16 with AVX2 and two FMA units, 4 otherwise), clock from /proc/cpuinfo.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

from verification.runs.runner import build_dir, results_dir

BENCHES = {"efit": "bench_efit", "mps": "bench_mps", "fem": "bench_fem"}


def _cpuinfo() -> tuple[float, set[str], str, int]:
    text = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    mhz = [float(m) for m in re.findall(r"cpu MHz\s*:\s*([\d.]+)", text)]
    flags = set(re.search(r"flags\s*:\s*(.*)", text).group(1).split()) if "flags" in text else set()
    vendor = (re.search(r"vendor_id\s*:\s*(\S+)", text) or re.search(r"()", "")).group(1)
    family = int((re.search(r"cpu family\s*:\s*(\d+)", text) or re.search(r"(0)", "0")).group(1))
    return (max(mhz) / 1e3 if mhz else 2.0), flags, vendor, family


def assumed_peak_flops_per_core() -> tuple[float, str]:
    """The hardware's double-precision peak per core: clock x flops per cycle of its widest FMA.
    AMD family 25 (Zen 3/4) executes AVX-512 as two 256-bit halves, so it counts as 16."""
    ghz, flags, vendor, family = _cpuinfo()
    if "avx512f" in flags and not (vendor == "AuthenticAMD" and family <= 25):
        per_cycle, isa = 32, "AVX-512, 2 FMA units"
    elif "avx512f" in flags:
        per_cycle, isa = 16, "AVX-512 on AMD Zen 4: 2 x 256-bit FMA"
    elif "avx2" in flags and "fma" in flags:
        per_cycle, isa = 16, "AVX2, 2 FMA units"
    else:
        per_cycle, isa = 4, "SSE2"
    return ghz * 1e9 * per_cycle, f"{ghz:.2f} GHz x {per_cycle} flops/cycle ({isa})"


def build_peak_flops_per_core(native: bool) -> tuple[float, str]:
    """The peak the portable build can reach: x86-64 baseline code has SSE2 (2 lanes) and no FMA,
    so at best one 2-lane multiply and one 2-lane add per pipe pair: 8 flops/cycle on a core with
    two multiply and two add pipes (Zen 4). A native build can use the hardware peak, and so can the
    kernels in MULTIVERSIONED, which the portable build compiles for three instruction sets and
    picks at run time."""
    if native:
        return assumed_peak_flops_per_core()
    ghz, _, _, _ = _cpuinfo()
    return ghz * 1e9 * 8, f"{ghz:.2f} GHz x 8 flops/cycle (SSE2, no FMA: the portable build)"


# Counter names of each solver's benchmark: rate, bytes and flops per update, triad bandwidth.
RATE = ("updates_per_s", "particle_steps_per_s", "dof_updates_per_s")
BYTES = ("bytes_per_update", "bytes_per_particle_step")
FLOPS = ("flops_per_update", "flops_per_particle_step")


def _first(entry: dict, names) -> float | None:
    for k in names:
        if isinstance(entry.get(k), (int, float)):
            return float(entry[k])
    return None


def normalise(entry: dict) -> dict | None:
    """One Google Benchmark entry -> the contract's fields (None if it is not a solver kernel).
    Counters are looked up by their exact names: a benchmark also reports its own bound
    (`bound_updates_per_s`), which must never be taken for the rate."""
    rate, bytes_ = _first(entry, RATE), _first(entry, BYTES)
    if rate is None or bytes_ is None:
        return None
    triad = _first(entry, ("triad_bytes_per_s",))
    if triad is None and isinstance(entry.get("triad_GBps"), (int, float)):
        triad = float(entry["triad_GBps"]) * 1e9
    threads = _first(entry, ("threads", "ranks"))
    if threads is None:
        m = re.search(r"threads:(\d+)|/(\d+)(?:/|$)", entry["name"])
        threads = float(next(g for g in m.groups() if g)) if m else 1.0
    return {"name": entry["name"], "updates_per_s": rate, "bytes_per_update": bytes_,
            "flops_per_update": _first(entry, FLOPS), "triad_bytes_per_s": triad,
            "threads": int(threads), "label": entry.get("label", "")}


def kernel_key(name: str) -> str:
    """The benchmark name without its thread count and Google Benchmark's run options."""
    key = re.sub(r"/(min_time:[\d.]+|real_time|threads:\d+)", "", name)
    key = re.sub(r"_(mean|median|stddev)$", "", key)
    return re.sub(r"/\d+$", "", key)


# Benchmarks run as repetitions in random interleaving, each figure the median: those whose goal is
# a ratio of two of their own kernels (issue #34: drp's composite step against its fused passes), so
# that the machine's drift between the two does not move the ratio (one ordered run gave 1.88 where
# interleaved medians gave 1.95-2.11).
INTERLEAVED = {"bench_mps": 3}


def run_bench(exe: Path, min_time: float | None) -> list[dict]:
    cmd = [str(exe), "--benchmark_format=json"]
    if min_time:
        cmd.append(f"--benchmark_min_time={min_time}")
    reps = INTERLEAVED.get(exe.name)
    if reps:
        cmd += [f"--benchmark_repetitions={reps}", "--benchmark_enable_random_interleaving=true",
                "--benchmark_report_aggregates_only=true"]
    print(f"[bench] {' '.join(cmd)}", file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{exe.name} failed: {proc.stderr.strip()[-500:]}")
    benchmarks = json.loads(proc.stdout)["benchmarks"]
    if reps:  # the medians only (their counters are the repetitions' medians)
        benchmarks = [b for b in benchmarks if b.get("aggregate_name") == "median"]
    return benchmarks


# The kernel each solver's row of the table stands for (the others are listed beside it): what the
# solver runs. EFIT's is its temporal blocking, 16 steps a block (the single fused step is the row
# "efit:BM_efit_step"). The MPS's is the fused seed step (the unfused passes are bm_step/.../fused:0); the
# FEM's the own cell-batched kernel (deal.II's MatrixFree is BM_fem_step_dealii, the row
# "fem:BM_fem_step_dealii/p:4").
HEADLINE = {"efit": "BM_efit_block/steps:16", "mps": "bm_step/list:0/variant:0/fused:1/composite:0",
            "fem": "BM_fem_step/p:4/sparse:0"}

# Whole runs for the 1 -> 2 thread scaling of the real programs (FEM scales by MPI ranks: its
# matrix-free operator runs one thread per rank). steel_plate at the scene resolutions, 5 us.
WHOLE_RUN_END = 5e-6


WHOLE_RUN_REPEATS = 3


def whole_runs(threads_list=(1, 2), repeats: int = WHOLE_RUN_REPEATS) -> dict:
    """Each solver's time loop (stepping_time_s) at 1 and 2 threads (FEM: ranks), unknown-steps/s:
    the median of `repeats` runs of each, 1 and 2 threads in turn (one disturbed run on a shared
    machine once read a 1 -> 2 scaling of 1.20 where the repeated runs gave 1.90)."""
    import tempfile
    from verification.analysis.results import read_results
    from verification.runs.runner import RunSpec
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        # The scene's own MPS (the seed) and the report's headline variant beside it.
        for key, method, extra in (("mps", "mps", ()), ("mps_drp_face", "mps", ("--variant", "drp", "--boundary", "face")),
                                   ("efit", "efit", ()), ("fem", "fem", ())):
            rec, samples = {}, {n: [] for n in threads_list}
            for rep in range(repeats):
                for n in threads_list:
                    spec = RunSpec(method, "scenes/steel_plate.toml", end=WHOLE_RUN_END,
                                   ranks=n if method == "fem" else 1, extra=extra)
                    path = Path(tmp) / f"{key}_{n}.h5"
                    cmd = spec.command(path, threads=n)
                    print(f"[bench] whole run {rep + 1}/{repeats}: {' '.join(cmd)}", file=sys.stderr, flush=True)
                    proc = subprocess.run(cmd, capture_output=True, text=True)
                    if proc.returncode != 0:
                        raise RuntimeError(f"{method} whole run failed: {proc.stderr.strip()[-300:]}")
                    a = read_results(path).attrs
                    # Old binaries (before the shared time loop) lack stepping_time_s: their loop is
                    # wall - setup (the MPS's wall then left its set-up out: wall itself).
                    if "stepping_time_s" in a:
                        loop = float(a["stepping_time_s"])
                    elif a["method"] == "mps":
                        loop = float(a["wall_time_s"])
                    else:
                        loop = float(a["wall_time_s"]) - float(a["setup_time_s"])
                    samples[n].append({"wall_time_s": float(a["wall_time_s"]),
                                       "setup_time_s": float(a["setup_time_s"]), "stepping_time_s": loop,
                                       "n_unknowns": int(a["n_unknowns"]), "n_steps": int(a["n_steps"]),
                                       "unknown_steps_per_s": int(a["n_unknowns"]) * int(a["n_steps"]) / loop})
            for n in threads_list:  # the run of median stepping time, and every run's
                ordered = sorted(samples[n], key=lambda r: r["stepping_time_s"])
                rec[str(n)] = dict(ordered[len(ordered) // 2], repeats=len(ordered),
                                   stepping_times_s=[r["stepping_time_s"] for r in samples[n]])
            for n in threads_list:
                r = rec[str(n)]
                r["setup_share"] = r["setup_time_s"] / r["wall_time_s"]
            if all(str(n) in rec for n in (1, 2)):
                # The time loop's scaling, and the whole run's (set-up and output included).
                rec["scaling_1_to_2"] = rec["2"]["unknown_steps_per_s"] / rec["1"]["unknown_steps_per_s"]
                rec["wall_scaling_1_to_2"] = rec["1"]["wall_time_s"] / rec["2"]["wall_time_s"]
            rec["parallel"] = "MPI ranks" if method == "fem" else "OpenMP threads"
            out[key] = rec
    return out


# Benchmarks whose kernels are compiled for the baseline, AVX2 + FMA and AVX-512 and picked by the
# CPU at run time (GCC target_clones): the MPS stencil passes of the seed and of the variants
# (mps/src/kernels.cpp), unfused (fused:0) and fused (fused:1, Operator::step), and the FEM's own
# cell-batched stiffness (fem_reference/src/cell_kernel.cpp); the MPS list path, deal.II's MatrixFree
# and the sparse matrix are baseline code.
MULTIVERSIONED = {f"bm_step/list:0/variant:{v}/fused:{f}/composite:{c}" for v in range(4) for f in (0, 1)
                  for c in (0, 1)} | {
    f"BM_fem_step/p:{p}/sparse:0" for p in (2, 4)}

# SPECFEM2D's throughput on this kind of machine: ~35 M GLL points per second per core (its
# published 2-D spectral-element figures; the yardstick for the FEM's matrix-free kernel).
SPECFEM2D_POINTS_PER_S_PER_CORE = 35e6


def gather(min_time: float | None = None, native: bool = False) -> dict:
    peak_core, peak_note = assumed_peak_flops_per_core()
    build_core, build_note = build_peak_flops_per_core(native)
    out: dict = {"peak_gflops": peak_core * (os.cpu_count() or 1) / 1e9, "peak_assumption": peak_note,
                 "build_peak_gflops": build_core * (os.cpu_count() or 1) / 1e9,
                 "build_peak_assumption": build_note, "native_build": native, "solvers": {}, "raw": {}}
    bandwidths = []
    for solver, name in BENCHES.items():
        exe = build_dir() / "bin" / name
        if not exe.exists():
            out["solvers"][solver] = {"missing": f"{exe} not built"}
            continue
        entries = [e for e in (normalise(b) for b in run_bench(exe, min_time)) if e]
        out["raw"][solver] = entries
        # One record per kernel variant (e.g. MPS stencil / list), its 1- and 2-thread runs paired.
        groups: dict[str, list[dict]] = {}
        for e in entries:
            groups.setdefault(kernel_key(e["name"]), []).append(e)
        for i, (key, es) in enumerate(groups.items()):
            best = {e["threads"]: e for e in es}
            two = best.get(2) or max(es, key=lambda e: e["threads"])
            one = best.get(1)
            bw = two["triad_bytes_per_s"]
            if bw:
                bandwidths.append(bw)
            flops = two["flops_per_update"]
            bound_bw = bw / two["bytes_per_update"] if bw else None
            bound_fl = peak_core * two["threads"] / flops if flops else None
            core = peak_core if key in MULTIVERSIONED else build_core
            build_fl = core * two["threads"] / flops if flops else None
            bound = min(b for b in (bound_bw, bound_fl) if b) if (bound_bw or bound_fl) else None
            bound_build = min(b for b in (bound_bw, build_fl) if b) if (bound_bw or build_fl) else None
            # Another benchmark function than the headline's keeps its name (BM_fem_step_dealii/p:4).
            same_fn = key.split("/", 1)[0] == HEADLINE[solver].split("/", 1)[0]
            label = solver if key == HEADLINE[solver] else f"{solver}:{key.split('/', 1)[-1] if same_fn else key}"
            rec = {
                "benchmark": key, "updates_per_s": two["updates_per_s"],
                "bytes_per_update": two["bytes_per_update"], "flops_per_update": flops,
                "bound_updates_per_s": bound, "bound_kind": "bandwidth" if bound == bound_bw else "flops",
                "ratio": two["updates_per_s"] / bound if bound else None,
                "ratio_to_build_bound": two["updates_per_s"] / bound_build if bound_build else None,
                "threads": two["threads"],
                "updates_per_s_1_thread": one["updates_per_s"] if one else None,
                "scaling_1_to_2": two["updates_per_s"] / one["updates_per_s"] if one and two is not one else None}
            if solver == "fem":
                # A 2-D vector GLL point carries two DoFs.
                per_core = (one or two)["updates_per_s"] / 2.0 / (one or two)["threads"]
                rec["gll_points_per_s_per_core"] = per_core
                rec["vs_specfem2d_per_core"] = per_core / SPECFEM2D_POINTS_PER_S_PER_CORE
            out["solvers"][label] = rec
    out["bandwidth_GBps"] = max(bandwidths) / 1e9 if bandwidths else None
    out["whole_runs"] = whole_runs()
    out["goals"] = goals(out)
    return out


# The goals of the second performance round (issue #34), each read from this run only: a kernel
# against the kernel it replaces in the same run, or against its bound at the fixed traffic the
# issue states (FEM 72, MPS drp 96, seed 88, EFIT 80 B per update: a kernel that moves less can pass
# 1). `why` is the diagnosis of the last measured state (docs/performance.md), not a measurement.
def goals(data: dict) -> list[dict]:
    sv = data.get("solvers", {})
    runs = data.get("whole_runs", {})

    def rate(label):
        r = sv.get(label) or {}
        return r.get("updates_per_s")

    def bound_ratio(label, fixed_bytes):
        r = sv.get(label) or {}
        bw = data.get("bandwidth_GBps")
        return r["updates_per_s"] / (bw * 1e9 / fixed_bytes) if r.get("updates_per_s") and bw else None

    def ratio(a, b):
        return a / b if a and b else None

    drp_after = rate("mps:list:0/variant:2/fused:1/composite:1")
    drp_before = rate("mps:list:0/variant:2/fused:1/composite:0")
    fem = sv.get("fem") or {}
    return [
        {"goal": "FEM p4 own kernel >= 4x SPECFEM2D per core", "value": fem.get("vs_specfem2d_per_core"),
         "target": 4.0, "also": bound_ratio("fem", 72.0), "also_name": "of its 72 B bound (>= 0.55)",
         "why": "since round 4 the batches run in chunks of cell rows, each row after the one below (the "
                "scatter-adds hit cache; four colours, each a sweep over the mesh, before), and K u is added "
                "into a vector the update zeroes (no pass zeroing it); the step is near the bandwidth of its "
                "streams (its own traffic: 80 B/DoF), so what is left is less traffic: the update fused into "
                "the cell sweep"},
        {"goal": "MPS drp step >= 2x the fused passes (same run)", "value": ratio(drp_after, drp_before),
         "target": 2.0, "also": bound_ratio("mps:list:0/variant:2/fused:1/composite:1", 96.0),
         "also_name": "of the 96 B bound",
         "why": "one composite stencil over u in the interior (small_strain); its sweep is bound by its ~50 "
                "unaligned loads a particle, the band's passes and the face-volume pass are ~20 % of the step"},
        {"goal": "MPS seed step >= 1.5x (same run)", "value": None, "target": 1.5,
         "also": bound_ratio("mps", 88.0), "also_name": "of the 88 B bound",
         "why": "not started: the seed has no composite stencil (its three passes compose to reach 6, "
                "169 points, more loads than the passes)"},
        {"goal": "MPS whole run 1 -> 2 threads >= 1.9", "value": (runs.get("mps") or {}).get("scaling_1_to_2"),
         "target": 1.9, "also": (runs.get("mps_drp_face") or {}).get("scaling_1_to_2"),
         "also_name": "drp/face's",
         "why": "the band update and the face-volume pass run in parallel since round 2; drp/face's is lower: "
                "its face-volume pass (3000 particles, scalar) and band passes weigh more beside the faster sweep"},
        {"goal": "EFIT step >= 1.3x the 80 B streaming bound (temporal blocking)", "value": bound_ratio("efit", 80.0),
         "target": 1.3, "also": ratio(rate("efit"), rate("efit:BM_efit_step")),
         "also_name": "x the single fused step (same run)",
         "why": "blocks of 16 steps, two wave fronts moving away from the middle row (one per thread), the "
                "receivers and displacement fields inside the sweep; each core then runs at its in-cache rate "
                "(~6.5e8 cell-updates/s, ~5.5 cycles: 26 loads and stores a cell-update)"},
    ]


def main(args) -> int:
    cache = build_dir() / "CMakeCache.txt"
    native = cache.exists() and "WAVE_NATIVE:BOOL=ON" in cache.read_text()
    data = gather(args.min_time, native=native)
    path = results_dir() / "bench.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))
    print(f"{'solver':>34} {'updates/s':>11} {'B/upd':>7} {'F/upd':>7} {'bound':>11} {'ratio':>6} "
          f"{'build':>6} {'1->2':>5}")
    for k, v in data["solvers"].items():
        if "missing" in v:
            print(f"{k:>34} {v['missing']}")
            continue
        f = lambda x, s: format(x, s) if x is not None else "-"  # noqa: E731
        print(f"{k:>34} {v['updates_per_s']:11.4g} {v['bytes_per_update']:7.1f} "
              f"{f(v['flops_per_update'], '7.1f')} {f(v['bound_updates_per_s'], '11.4g')} "
              f"{f(v['ratio'], '6.2f')} {f(v['ratio_to_build_bound'], '6.2f')} {f(v['scaling_1_to_2'], '5.2f')}")
    for m, w in data["whole_runs"].items():
        print(f"whole run {m} ({w['parallel']}): " + ", ".join(
            f"{n}: {w[n]['unknown_steps_per_s']:.4g} unknown-steps/s" for n in ("1", "2") if n in w) +
            (f"; 1->2 {w['scaling_1_to_2']:.2f}" if "scaling_1_to_2" in w else ""))
    print("goals of issue #34 (this run):")
    for g in data["goals"]:
        v = g["value"]
        state = "-" if v is None else ("met" if v >= g["target"] else "not met")
        also = f"; {g['also']:.2f} {g['also_name']}" if g["also"] is not None else ""
        print(f"  {g['goal']}: {'-' if v is None else format(v, '.3f')} ({state}){also}. {g['why']}")
    print(f"triad bandwidth {data['bandwidth_GBps']} GB/s; peak assumed {data['peak_gflops']:.0f} "
          f"GFLOP/s ({data['peak_assumption']}); the build's peak {data['build_peak_gflops']:.0f} GFLOP/s "
          f"({data['build_peak_assumption']}); wrote {path}", file=sys.stderr)
    return 0
