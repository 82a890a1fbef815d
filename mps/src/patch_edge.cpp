#include "mps/patch_edge.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "mps/solver.hpp"

namespace wave::mps {

namespace {

// One run of the model: its state and which top-row particles it prescribes or springs.
struct ModelRun {
    std::vector<double> u1, u3, v1, v3, a1, a3;
    std::vector<std::int64_t> prescribed;
    std::vector<std::int64_t> sprung;
    double g = 0.0;  // spring k / (rho v l0^2) of each sprung particle
};

}  // namespace

PatchEdgeRole patch_edge_role(double x1, double center, double half_width, double l0) {
    const double e = 0.5 - (std::abs(x1 - center) - half_width) / l0;
    if (e >= 1.0 - 1e-9) return {PatchEdgeRole::prescribed, 1.0};
    if (e <= 1e-9) return {PatchEdgeRole::free, 0.0};
    if (e >= kMaxSpringFraction - 1e-9) return {PatchEdgeRole::prescribed, 1.0};
    return {PatchEdgeRole::spring, e};
}

EdgeFractions edge_fractions(const ModelSettings& like, const EdgeModel& m, double k_a, double k_b) {
    const std::int64_t P = m.half_width, B = m.patch_half_width;
    ModelSettings s = like;
    s.kinematics = Kinematics::small_strain;
    s.jitter = 0.0;
    s.path = NeighbourPath::stencil;
    s.n1 = lattice_count(s.boundary, 2 * P);
    s.n3 = lattice_count(s.boundary, P);
    Operator op(s);
    const auto n = static_cast<std::size_t>(op.size());
    const double l0 = s.l0, rho = s.material.rho, c33 = s.material.C33;
    const double c_slow = std::sqrt(std::min(s.material.C55, s.material.C33) / rho);
    const double T = m.period * l0 / c_slow, t_end = T + m.travel * l0 / std::sqrt(c33 / rho);
    const double center = 0.5 * (lattice_position(s.boundary, 0, l0) + lattice_position(s.boundary, s.n1 - 1, l0));
    // The edge on a particle: the half-width is B l0 from the centre particle (both lattices put
    // a particle there: 2 P cells, n1 odd on the face lattice; on the cell lattice, the centre is
    // between two particles, so the edge is moved to the nearest particle centre).
    double half = static_cast<double>(B) * l0;
    if (s.boundary == Boundary::cell) half += 0.5 * l0;
    std::vector<std::int64_t> inner, edges;
    for (std::int64_t i = 0; i < s.n1; ++i) {
        const double d = std::abs(op.x1()[static_cast<std::size_t>(i)] - center) - half;
        if (std::abs(d) < 1e-9 * l0) edges.push_back(i);
        else if (d < 0.0) inner.push_back(i);
    }
    auto make = [&](bool edge_prescribed, double k_over_c33) {
        ModelRun r;
        for (auto* v : {&r.u1, &r.u3, &r.v1, &r.v3, &r.a1, &r.a3}) v->assign(n, 0.0);
        r.prescribed = inner;
        if (edge_prescribed) r.prescribed.insert(r.prescribed.end(), edges.begin(), edges.end());
        if (k_over_c33 > 0.0) r.sprung = edges, r.g = k_over_c33 * c33 / (rho * op.volumes().volume(edges.front()) * l0 * l0);
        return r;
    };
    const double dt = 0.5 * stable_dt(s, 96, std::max(k_a, k_b)).dt.dt_max;
    const auto steps = static_cast<std::int64_t>(std::ceil(t_end / dt));
    auto src = [&](double t, double& v) {
        if (t <= 0.0 || t >= T) return v = 0.0, 0.0;
        const double w = 2.0 * std::numbers::pi / T;
        v = 0.5 * w * std::sin(w * t);
        return 0.5 * (1.0 - std::cos(w * t));
    };
    auto step = [&](ModelRun& r, double t) {
        op.acceleration(r.u1, r.u3, r.a1, r.a3);
        double ds = 0.0;
        const double sv = src(t, ds);
        for (const std::int64_t p : r.sprung) r.a3[static_cast<std::size_t>(p)] += r.g * (sv - r.u3[static_cast<std::size_t>(p)]);
        (void)symplectic_euler(dt, r.a1, r.a3, r.v1, r.v3, r.u1, r.u3);
        const double s1 = src(t + dt, ds);
        for (const std::int64_t p : r.prescribed) r.u3[static_cast<std::size_t>(p)] = s1, r.v3[static_cast<std::size_t>(p)] = ds;
    };
    // P, F and the two sprung runs step together.
    EdgeFractions out;
    ModelRun rp = make(true, 0.0), rf = make(false, 0.0);
    ModelRun rk[2] = {make(false, k_a), make(false, k_b)};
    double num[2] = {0.0, 0.0}, den = 0.0;
    for (std::int64_t q = 0; q < steps; ++q) {
        const double t = static_cast<double>(q) * dt;
        step(rp, t), step(rf, t), step(rk[0], t), step(rk[1], t);
        for (std::size_t i = 0; i < n; ++i) {
            const double d1 = rp.u1[i] - rf.u1[i], d3 = rp.u3[i] - rf.u3[i];
            const double m1 = 0.5 * (rp.u1[i] + rf.u1[i]), m3 = 0.5 * (rp.u3[i] + rf.u3[i]);
            for (int j = 0; j < 2; ++j) num[j] += (rk[j].u1[i] - m1) * d1 + (rk[j].u3[i] - m3) * d3;
            den += d1 * d1 + d3 * d3;
        }
    }
    out.e[0] = num[0] / den + 0.5, out.e[1] = num[1] / den + 0.5;
    out.n1 = s.n1, out.n3 = s.n3, out.steps = steps;
    return out;
}

PatchEdgeCalibration calibrate_patch_edge(const ModelSettings& like) {
    // Two trial springs; the series law e = k / (k + k0) gives k0 = k (1 - e) / e at each; k0(e)
    // linear between them, taken at e = 1/2.
    PatchEdgeCalibration c;
    c.trial_over_c33[0] = 0.45, c.trial_over_c33[1] = 0.9;
    const EdgeFractions f = edge_fractions(like, EdgeModel{}, c.trial_over_c33[0], c.trial_over_c33[1]);
    double k0[2];
    for (int j = 0; j < 2; ++j) {
        c.trial_fraction[j] = f.e[j];
        k0[j] = c.trial_over_c33[j] * (1.0 - f.e[j]) / f.e[j];
    }
    const double w = (0.5 - f.e[0]) / (f.e[1] - f.e[0]);
    c.k0_over_c33 = k0[0] + w * (k0[1] - k0[0]);
    c.n1 = f.n1, c.n3 = f.n3, c.steps = f.steps;
    return c;
}

}  // namespace wave::mps
