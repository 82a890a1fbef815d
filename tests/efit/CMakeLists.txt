# EFIT tests. Tiers (see tests/CMakeLists.txt): kernel identities ~1e-12, regression ~1e-3,
# cross-method / analytic ~1e-2; each test names its tier.
wave_add_gtest(test_efit
  SOURCES test_efit_kernels.cpp test_efit_properties.cpp test_efit_frontend.cpp
  LIBS efit::lib wave::hdf5)
add_dependencies(test_efit efit_solver)

# Studies on finer grids (minutes): the physics checks against the Christoffel times and the
# convergence order.
wave_add_gtest(test_efit_studies
  SOURCES test_efit_studies.cpp
  LIBS efit::lib
  LABELS slow)
