// Bilinear interpolation on a regular grid of nodes, shared by receivers and snapshots of all
// solvers whose unknowns live on lattices (EFIT's staggered grids, MPS's particle lattice).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace wave {

struct BilinearStencil {
    std::array<std::int64_t, 4> index{};  // into a [n3][n1] row-major field
    std::array<double, 4> weight{};

    [[nodiscard]] double apply(std::span<const double> field) const {
        return weight[0] * field[index[0]] + weight[1] * field[index[1]] +
               weight[2] * field[index[2]] + weight[3] * field[index[3]];
    }
};

// Nodes at (origin1 + i h1, origin3 + k h3), i < n1, k < n3. Points outside the node range are
// clamped to it (constant extrapolation, e.g. over the half cell between a face and the first
// row of MPS particles).
struct RegularGrid {
    double origin1 = 0.0;
    double origin3 = 0.0;
    double h1 = 1.0;
    double h3 = 1.0;
    std::int64_t n1 = 1;
    std::int64_t n3 = 1;

    [[nodiscard]] BilinearStencil stencil(double x1, double x3) const;
};

// The common snapshot sampling grid of a scene: x = 0, s, 2s, ... up to the face (inclusive).
struct SnapshotGrid {
    std::vector<double> x1;
    std::vector<double> x3;
};

struct Scene;
[[nodiscard]] SnapshotGrid make_snapshot_grid(const Scene& scene);

}  // namespace wave
