"""The three tolerance tiers of the suite's tests (style.md §7), declared once for Python; the C++
tests have the same numbers in tests/tiers.hpp. Each test names the tier it is in by its constant.

* KERNEL: identities of a kernel or an analytic formula (exact up to round-off).
* REGRESSION: a run against the suite's own stored results (the solvers are deterministic: another
  CPU's FMA moves them ~1e-15; a looser tier would let a real change through unnoticed, and the
  numerics version relies on this tier to see every change that moves results).
* CROSS_METHOD: two methods, or a method and an analytic solution, on the same problem.
"""
KERNEL = 1e-12
REGRESSION = 1e-10
CROSS_METHOD = 1e-2
