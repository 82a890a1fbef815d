"""Command line of the harness: python3 -m verification COMMAND (./suite COMMAND calls it)."""
from __future__ import annotations

import argparse


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="suite", description="Verification suite for elastic-wave solvers")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("report", help="run the three solvers on the built-in scenes and write report/")
    r.add_argument("--scene", dest="scenes", action="append", help="only this scene (repeatable)")
    r.add_argument("--threads", type=int, default=None)
    r.add_argument("--quiet", action="store_true", help="no solver progress lines")
    r.add_argument("--ci", action="store_true", help="the coarse CI scenes instead of the full ones")
    r.add_argument("--out", default=None, help="output folder (default report/)")
    r.add_argument("--no-store", action="store_true",
                   help="recompute the reference levels instead of taking them from verification/reference_runs")

    st = sub.add_parser("store", help="put the report's reference and cross-check level runs from the cache "
                                      "into verification/reference_runs")
    st.add_argument("--scene", dest="scenes", action="append", help="only this scene (repeatable)")
    st.add_argument("--prune", action="store_true", help="remove stored runs that no current level run has")

    g = sub.add_parser("regress", help="the CI regression check against stored baselines")
    g.add_argument("--update", action="store_true", help="rewrite the baselines and say what moved")
    g.add_argument("--threads", type=int, default=None)

    c = sub.add_parser("convergence", help="error, wall time and observed order over spacings")
    c.add_argument("--scene", required=True, help="scene name (steel_plate) or file")
    c.add_argument("--method", required=True, choices=("mps", "efit", "fem"))
    c.add_argument("--spacings", required=True, help="comma-separated spacings in m, e.g. 4e-4,2e-4,1e-4")
    c.add_argument("--variant", action="append", default=[],
                   help="OPTION=v1,v2: run the solver option --OPTION at each value side by side")
    c.add_argument("--threads", type=int, default=None)
    c.add_argument("--quiet", action="store_true")

    b = sub.add_parser("bench", help="kernel benchmarks of the three solvers -> results/bench.json")
    b.add_argument("--min-time", type=float, default=None, help="Google Benchmark min time (s)")

    from verification import stability
    stability.add_arguments(sub.add_parser("stability", help="stability limits and energy on the hard cases (scenes/hard)"))
    args = p.parse_args(argv)
    if args.command == "report":
        if args.no_store:
            import os
            os.environ["WAVE_NO_STORE"] = "1"
        from verification import report
        return report.main(args)
    if args.command == "store":
        from verification import store
        return store.main(args)
    if args.command == "regress":
        from verification import regress
        return regress.main(args)
    if args.command == "convergence":
        from verification import convergence
        return convergence.main(args)
    if args.command == "bench":
        from verification import bench
        return bench.main(args)
    if args.command == "stability":
        return stability.main(args)
    return 2
