# MPS tests. Tiers: kernel identities (~1e-12), regression (~1e-3), analytic (~1e-2).
wave_add_gtest(test_mps_kernels SOURCES test_mps_kernels.cpp LIBS mps_core)
wave_add_gtest(test_mps_dispersion SOURCES test_mps_dispersion.cpp LIBS mps_core Eigen3::Eigen)
