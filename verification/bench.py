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

from verification.runner import build_dir, results_dir

BENCHES = {"efit": "bench_efit", "mps": "bench_mps", "fem": "bench_fem"}


def assumed_peak_flops_per_core() -> tuple[float, str]:
    text = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    mhz = [float(m) for m in re.findall(r"cpu MHz\s*:\s*([\d.]+)", text)]
    flags = set(re.search(r"flags\s*:\s*(.*)", text).group(1).split()) if "flags" in text else set()
    ghz = max(mhz) / 1e3 if mhz else 2.0
    if "avx512f" in flags:
        per_cycle, isa = 32, "AVX-512, 2 FMA units"
    elif "avx2" in flags and "fma" in flags:
        per_cycle, isa = 16, "AVX2, 2 FMA units"
    else:
        per_cycle, isa = 4, "SSE2"
    return ghz * 1e9 * per_cycle, f"{ghz:.2f} GHz x {per_cycle} flops/cycle ({isa})"


def _counter(entry: dict, pattern: str):
    for k, v in entry.items():
        if re.search(pattern, k) and isinstance(v, (int, float)):
            return float(v)
    return None


def normalise(entry: dict) -> dict | None:
    """One Google Benchmark entry -> the contract's fields (None if it is not a solver kernel)."""
    rate = _counter(entry, r"(updates|steps)_per_s$")
    bytes_ = _counter(entry, r"^bytes_per_")
    if rate is None or bytes_ is None:
        return None
    flops = _counter(entry, r"^flops_per_")
    triad = _counter(entry, r"triad")
    if triad is not None and triad < 1e5:  # reported in GB/s
        triad *= 1e9
    threads = _counter(entry, r"^threads$") or _counter(entry, r"^ranks$")
    if threads is None:
        m = re.search(r"threads:(\d+)|/(\d+)(?:/|$)", entry["name"])
        threads = float(next(g for g in m.groups() if g)) if m else 1.0
    return {"name": entry["name"], "updates_per_s": rate, "bytes_per_update": bytes_,
            "flops_per_update": flops, "triad_bytes_per_s": triad, "threads": int(threads)}


def run_bench(exe: Path, min_time: float | None) -> list[dict]:
    cmd = [str(exe), "--benchmark_format=json"]
    if min_time:
        cmd.append(f"--benchmark_min_time={min_time}")
    print(f"[bench] {' '.join(cmd)}", file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{exe.name} failed: {proc.stderr.strip()[-500:]}")
    return json.loads(proc.stdout)["benchmarks"]


def gather(min_time: float | None = None) -> dict:
    peak_core, peak_note = assumed_peak_flops_per_core()
    out: dict = {"peak_gflops": peak_core * (os.cpu_count() or 1) / 1e9, "peak_assumption": peak_note,
                 "solvers": {}, "raw": {}}
    bandwidths = []
    for solver, name in BENCHES.items():
        exe = build_dir() / "bin" / name
        if not exe.exists():
            out["solvers"][solver] = {"missing": f"{exe} not built"}
            continue
        entries = [e for e in (normalise(b) for b in run_bench(exe, min_time)) if e]
        out["raw"][solver] = entries
        # One record per kernel variant (e.g. MPS stencil / list): group by name without threads.
        groups: dict[str, list[dict]] = {}
        for e in entries:
            key = re.sub(r"(/threads:\d+|/\d+$|/real_time|_mean|_median)", "", e["name"])
            groups.setdefault(key, []).append(e)
        for i, (key, es) in enumerate(sorted(groups.items())):
            best = {e["threads"]: e for e in es}
            two, one = best.get(2) or max(es, key=lambda e: e["threads"]), best.get(1)
            bw = two["triad_bytes_per_s"]
            if bw:
                bandwidths.append(bw)
            bound_bw = bw / two["bytes_per_update"] if bw else None
            bound_fl = (peak_core * two["threads"] / two["flops_per_update"]
                        if two["flops_per_update"] else None)
            bound = min(b for b in (bound_bw, bound_fl) if b) if (bound_bw or bound_fl) else None
            label = solver if i == 0 else f"{solver}:{key.split('/', 1)[-1]}"
            out["solvers"][label] = {
                "benchmark": key, "updates_per_s": two["updates_per_s"],
                "bytes_per_update": two["bytes_per_update"], "flops_per_update": two["flops_per_update"],
                "bound_updates_per_s": bound, "bound_kind": "bandwidth" if bound == bound_bw else "flops",
                "ratio": two["updates_per_s"] / bound if bound else None, "threads": two["threads"],
                "scaling_1_to_2": two["updates_per_s"] / one["updates_per_s"] if one and two is not one else None}
    out["bandwidth_GBps"] = max(bandwidths) / 1e9 if bandwidths else None
    return out


def main(args) -> int:
    data = gather(args.min_time)
    path = results_dir() / "bench.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))
    print(f"{'solver':>22} {'updates/s':>11} {'B/upd':>7} {'F/upd':>7} {'bound':>11} {'ratio':>6} {'1->2':>5}")
    for k, v in data["solvers"].items():
        if "missing" in v:
            print(f"{k:>22} {v['missing']}")
            continue
        f = lambda x, s: format(x, s) if x is not None else "-"  # noqa: E731
        print(f"{k:>22} {v['updates_per_s']:11.4g} {v['bytes_per_update']:7.1f} "
              f"{f(v['flops_per_update'], '7.1f')} {f(v['bound_updates_per_s'], '11.4g')} "
              f"{f(v['ratio'], '6.2f')} {f(v['scaling_1_to_2'], '5.2f')}")
    print(f"triad bandwidth {data['bandwidth_GBps']} GB/s; peak assumed {data['peak_gflops']:.0f} "
          f"GFLOP/s ({data['peak_assumption']}); wrote {path}", file=sys.stderr)
    return 0
