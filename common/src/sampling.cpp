#include "wave/sampling.hpp"

#include <algorithm>
#include <cmath>

#include "wave/scene.hpp"

namespace wave {

BilinearStencil RegularGrid::stencil(double x1, double x3) const {
    auto axis = [](double x, double origin, double h, std::int64_t n, std::int64_t& i, double& f) {
        if (n == 1) {
            i = 0;
            f = 0.0;
            return;
        }
        const double s = std::clamp((x - origin) / h, 0.0, static_cast<double>(n - 1));
        i = std::min<std::int64_t>(static_cast<std::int64_t>(std::floor(s)), n - 2);
        f = s - static_cast<double>(i);
    };
    std::int64_t i = 0, k = 0;
    double f1 = 0.0, f3 = 0.0;
    axis(x1, origin1, h1, n1, i, f1);
    axis(x3, origin3, h3, n3, k, f3);
    const std::int64_t di = n1 > 1 ? 1 : 0, dk = n3 > 1 ? n1 : 0;
    BilinearStencil s;
    const std::int64_t base = k * n1 + i;
    s.index = {base, base + di, base + dk, base + dk + di};
    s.weight = {(1 - f1) * (1 - f3), f1 * (1 - f3), (1 - f1) * f3, f1 * f3};
    return s;
}

SnapshotGrid make_snapshot_grid(const Scene& scene) {
    SnapshotGrid g;
    const double h = scene.snapshots.spacing;
    auto axis = [h](double length, std::vector<double>& x) {
        const auto n = static_cast<std::int64_t>(std::floor(length / h + 1e-9));
        for (std::int64_t i = 0; i <= n; ++i) x.push_back(std::min(length, i * h));
    };
    axis(scene.width, g.x1);
    axis(scene.height, g.x3);
    return g;
}

}  // namespace wave
