// MPI (through deal.II) for the in-process FEM tests: one session per test process.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "fem/fem_reference.hpp"

namespace wave::fem_test {

class MpiEnvironment : public ::testing::Environment {
public:
    void SetUp() override {
        static char name[] = "fem_test";
        static char* args[] = {name, nullptr};
        int argc = 1;
        char** argv = args;
        session_ = std::make_unique<wave::fem::MpiSession>(argc, argv);
    }
    void TearDown() override { session_.reset(); }

private:
    std::unique_ptr<wave::fem::MpiSession> session_;
};

inline ::testing::Environment* const mpi_environment =
    ::testing::AddGlobalTestEnvironment(new MpiEnvironment);

}  // namespace wave::fem_test
