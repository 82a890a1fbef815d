"""Command line of the harness: python3 -m verification COMMAND (./suite COMMAND calls it)."""
from __future__ import annotations

import argparse
import errno
import signal
import sys


def main(argv=None) -> int:
    from verification.runs import methods
    try:
        known = methods.registry().names
    except methods.RegistryError as e:
        print(f"suite: error: {e}", file=sys.stderr)
        return 2
    p = argparse.ArgumentParser(prog="suite", description="Verification suite for elastic-wave solvers")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("report", help="run the three solvers on the built-in scenes and write report/")
    r.add_argument("--scene", dest="scenes", action="append", help="only this scene (repeatable)")
    r.add_argument("--threads", type=int, default=None)
    r.add_argument("--quiet", action="store_true", help="no solver progress lines")
    r.add_argument("--ci", action="store_true", help="the coarse CI scenes instead of the full ones")
    r.add_argument("--out", default=None, help="output folder (default report/)")
    r.add_argument("--strict", action="store_true",
                   help="refuse a stored reference built with other numerics versions than the solvers' current ones")

    g = sub.add_parser("regress", help="the CI regression check against stored baselines")
    g.add_argument("--update", action="store_true", help="rewrite the baselines and say what moved")
    g.add_argument("--force", action="store_true",
                   help="with --update: rewrite a baseline that moved under an unchanged numerics version")
    g.add_argument("--threads", type=int, default=None)

    c = sub.add_parser("convergence", help="error, wall time and observed order over spacings")
    c.add_argument("--scene", required=True, help="scene name (steel_plate) or file")
    c.add_argument("--method", required=True, choices=known, help="a registered method (methods.toml)")
    c.add_argument("--spacings", required=True, help="comma-separated spacings in m, e.g. 4e-4,2e-4,1e-4")
    c.add_argument("--variant", action="append", default=[],
                   help="OPTION=v1,v2: run the solver option --OPTION at each value side by side")
    c.add_argument("--threads", type=int, default=None)
    c.add_argument("--quiet", action="store_true")
    from verification.runs import executors
    executors.add_argument(c)

    b = sub.add_parser("bench", help="kernel benchmarks of the three solvers -> results/bench.json")
    b.add_argument("--min-time", type=float, default=None, help="Google Benchmark min time (s)")

    from verification import stability
    from verification.truth import exact, reference_build
    exact.add_arguments(sub.add_parser(
        "exact", help="the exact half-space histories of a traction scene (Lamb's problem) -> results file"))
    reference_build.add_arguments(sub.add_parser(
        "reference", help="build, verify or show a scene's stored reference (verification/references/)"))
    stability.add_arguments(sub.add_parser("stability", help="stability limits and energy on the hard cases (scenes/hard)"))
    from verification.page import answer_table
    from verification.runs import homogeneity
    answer_table.add_arguments(sub.add_parser(
        "answer-table", help="the answer table (Markdown) from a report's summary.json; --readme FILE rewrites it there"))
    homogeneity.add_arguments(sub.add_parser(
        "homogeneity", help="a run at the scene's amplitude against one at 1/100 of it, scaled: is the method linear?"))
    from verification import compare
    compare.add_arguments(sub.add_parser(
        "compare", help="score results made anywhere (HDF5, CSV, SPECFEM2D) against the scene's best truth"))
    from verification import decompose
    decompose.add_arguments(sub.add_parser(
        "decompose", help="where an MPS run's error lives: time step, patch edges, plane wave, sampling"))
    args = p.parse_args(argv)
    from verification.runs.runner import SolverFailed
    try:
        code = _dispatch(args)
        # The work is done and written: a Ctrl-C from here to the exit (the interpreter's shutdown,
        # when Python no longer turns SIGINT into KeyboardInterrupt) must not kill the process by the
        # signal and turn a finished command into a failed one.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        return code
    except KeyboardInterrupt:
        # SIGINT (Ctrl-C): the solver in flight stopped too (exit 130, no file); what is cached stays
        # valid, so running the same command again carries on where this one stopped.
        print(f"suite {args.command}: interrupted; run it again to carry on (finished runs are cached)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except SolverFailed as e:
        # A solver killed or broken where the command cannot carry on without it (its --describe).
        print(f"suite {args.command}: error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        # A fault of the machine (disk full, quota, I/O error, permissions) while the harness reads or
        # writes its own files: one line naming the file and the cause, not a traceback.
        what = f"{e.filename}: " if e.filename else ""
        cause = e.strerror or str(e)
        print(f"suite {args.command}: error: {what}{cause}", file=sys.stderr)
        return EXIT_CANNOT_WRITE if e.errno in WRITE_ERRNOS else 1


# The solvers' exit codes for the same faults (common/include/wave/cli.hpp, README "Exit codes").
EXIT_CANNOT_WRITE = 4
EXIT_INTERRUPTED = 130
WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS}


def _dispatch(args) -> int:
    from verification import stability
    from verification.truth import exact, reference_build
    if args.command == "report":
        from verification.page import report
        return report.main(args)
    if args.command == "regress":
        from verification import regress
        return regress.main(args)
    if args.command == "convergence":
        from verification import convergence
        return convergence.main(args)
    if args.command == "bench":
        from verification import bench
        return bench.main(args)
    if args.command == "reference":
        return reference_build.main(args)
    if args.command == "stability":
        return stability.main(args)
    if args.command == "exact":
        return exact.main(args)
    if args.command == "answer-table":
        from verification.page import answer_table
        return answer_table.main(args)
    if args.command == "compare":
        from verification import compare
        return compare.main(args)
    if args.command == "decompose":
        from verification import decompose
        return decompose.main(args)
    if args.command == "homogeneity":
        from verification.runs import homogeneity
        return homogeneity.main(args)
    return 2
