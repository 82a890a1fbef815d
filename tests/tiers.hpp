// The three tolerance tiers of the suite's tests (style.md §7), declared once for C++. They mirror
// verification/analysis/tiers.py (KERNEL, REGRESSION, CROSS_METHOD) number for number; a pytest
// (verification/tests/test_tiers.py) reads this file and fails when the two differ. Each test
// names the tier it is in by its constant; a threshold that belongs to one test only (a quoted
// value's rounding, a study's expected order) is a named constant at the top of that test file.
#pragma once

namespace wave::tiers {

// Identities of a kernel or an analytic formula: exact up to round-off, relative to the scale of
// the compared quantity.
inline constexpr double kernel = 1e-12;

// A run against the suite's own stored results, or two runs that must agree to what only the
// order of floating-point sums changes (threads, MPI ranks, FMA on another CPU move them
// ~1e-15): the solvers are deterministic, and a looser tier would let a real change through.
inline constexpr double regression = 1e-10;

// Two methods, or a method and an analytic solution, on the same problem.
inline constexpr double cross_method = 1e-2;

}  // namespace wave::tiers
