# MPS tests. Tiers: kernel identities (~1e-12), regression (~1e-3), analytic (~1e-2).
wave_add_gtest(test_mps_kernels SOURCES test_mps_kernels.cpp LIBS mps_core)
wave_add_gtest(test_mps_dispersion SOURCES test_mps_dispersion.cpp LIBS mps_core Eigen3::Eigen)
wave_add_gtest(test_mps_waves SOURCES test_mps_waves.cpp LIBS mps_core)
wave_add_gtest(test_mps_slow SOURCES test_mps_slow.cpp LIBS mps_core LABELS slow)
wave_add_gtest(test_mps_solver SOURCES test_mps_solver.cpp LIBS wave::hdf5)
add_dependencies(test_mps_solver mps_solver)
wave_add_gtest(test_mps_variants SOURCES test_mps_variants.cpp LIBS mps_core Eigen3::Eigen)
wave_add_gtest(test_mps_kinematics SOURCES test_mps_kinematics.cpp LIBS mps_core)
