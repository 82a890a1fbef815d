# FEM reference tests. Tiers (see tests/CMakeLists.txt): kernel identities ~1e-12, regression
# ~1e-3, cross-method / analytic ~1e-2; each test names its tier.
#
# test_fem_kernel: in-process, through the deal.II-free library interface (MPI initialised once
# per test process). test_fem_cli: the real fem_solver (and mpirun) end to end; it initialises no
# MPI itself, so mpirun can be started from it.
wave_add_gtest(test_fem_kernel
  SOURCES test_fem_kernel.cpp
  LIBS fem_reference wave::common)

wave_add_gtest(test_fem_cli
  SOURCES test_fem_cli.cpp
  LIBS wave::common wave::hdf5)
add_dependencies(test_fem_cli fem_solver test_fem_kernel)  # OwnKernelOnTwoRanks runs test_fem_kernel under mpirun

# The spatial convergence order for p = 1, 2 against a p = 6 reference (about a minute).
wave_add_gtest(test_fem_studies
  SOURCES test_fem_studies.cpp
  LIBS fem_reference wave::common
  LABELS slow)
