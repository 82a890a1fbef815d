#include "mps/model.hpp"

#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <numeric>
#include <random>
#include <stdexcept>
#include <utility>

#include "wave/cli.hpp"
#include "wave/sampling.hpp"

namespace wave::mps {

Rotation parse_rotation(const std::string& s) {
    if (s == "polar") return Rotation::polar;
    if (s == "bond") return Rotation::bond;
    if (s == "none") return Rotation::none;
    throw BadInput("mps.rotation: \"" + s + "\" is not one of polar, bond, none");
}

const char* to_string(Rotation r) {
    switch (r) {
        case Rotation::polar: return "polar";
        case Rotation::bond: return "bond";
        case Rotation::none: return "none";
    }
    return "?";
}

Variant parse_variant(const std::string& s) {
    if (s == "seed") return Variant::seed;
    if (s == "corrected") return Variant::corrected;
    if (s == "lsmps") return Variant::lsmps;
    if (s == "drp") return Variant::drp;
    throw BadInput("mps.variant: \"" + s + "\" is not one of seed, corrected, lsmps, drp");
}

const char* to_string(Variant v) {
    switch (v) {
        case Variant::seed: return "seed";
        case Variant::corrected: return "corrected";
        case Variant::lsmps: return "lsmps";
        case Variant::drp: return "drp";
    }
    return "?";
}

Boundary parse_boundary(const std::string& s) {
    if (s == "cell") return Boundary::cell;
    if (s == "face") return Boundary::face;
    throw BadInput("mps.boundary: \"" + s + "\" is not one of cell, face");
}

const char* to_string(Boundary b) { return b == Boundary::face ? "face" : "cell"; }

Kinematics parse_kinematics(const std::string& s) {
    if (s == "small_strain") return Kinematics::small_strain;
    if (s == "green_lagrange") return Kinematics::green_lagrange;
    throw BadInput("mps.kinematics: \"" + s + "\" is not one of small_strain, green_lagrange");
}

const char* to_string(Kinematics k) { return k == Kinematics::green_lagrange ? "green_lagrange" : "small_strain"; }

Stabilisation parse_stabilisation(const std::string& s) {
    if (s == "isotropic") return Stabilisation::isotropic;
    if (s == "axis") return Stabilisation::axis;
    throw BadInput("mps.stabilisation: \"" + s + "\" is not one of isotropic, axis");
}

const char* to_string(Stabilisation s) { return s == Stabilisation::axis ? "axis" : "isotropic"; }

double lattice_position(Boundary b, std::int64_t i, double l0) {
    return (static_cast<double>(i) + (b == Boundary::face ? 0.0 : 0.5)) * l0;
}

std::int64_t lattice_count(Boundary b, std::int64_t cells) { return b == Boundary::face ? cells + 1 : cells; }

FaceVolumes face_volumes(const ModelSettings& s) {
    FaceVolumes fv;
    if (s.boundary != Boundary::face) return fv;
    for (std::int64_t k = 0; k < s.n3; ++k)
        for (std::int64_t i = 0; i < s.n1; ++i) {
            const double v = ((i == 0 || i == s.n1 - 1) ? 0.5 : 1.0) * ((k == 0 || k == s.n3 - 1) ? 0.5 : 1.0);
            if (v == 1.0) continue;
            fv.index.push_back(k * s.n1 + i);
            fv.deficit.push_back(1.0 - v);
            fv.inv_v.push_back(1.0 / v);
        }
    return fv;
}

std::vector<Offset> variant_offsets(const ModelSettings& s) {
    if (s.variant != Variant::drp) return lattice_offsets(s.l0, s.re_over_l0);
    std::vector<Offset> out;
    const double l0 = s.l0;
    for (int d : {1, 2})
        for (auto [di, dk] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
            const double w = d == 1 ? 1.0 : s.drp_w2, r = d * l0;
            out.push_back({d * di, d * dk, d * di * l0, d * dk * l0, w, w / (r * r), d == 2});
        }
    return out;
}

double variant_kappa(const ModelSettings& s) {
    const double f = s.variant == Variant::drp ? s.drp_kappa_over_c55 : kCorrectedKappaOverC55;
    return f * s.material.C55;
}

AxisModuli axis_moduli(const ModelSettings& s) {
    const double kappa = variant_kappa(s);
    AxisModuli m{kappa, kappa, kappa, kappa};
    if (s.stabilisation != Stabilisation::axis) return m;
    // The interior symbol of drp (mps/tools/drp_design.py, l0 = 1): per axis a the gradient
    // g_a = (2 sin k_a + w2 sin 2k_a) / m2 and the residual e_a = L_a - g_a^2,
    // L_a = (2 / m2) (2 (1 - cos k_a) + w2 / 2 (1 - cos 2k_a)), m2 = 2 + 2 w2;
    // rho omega^2 = eig[ Gamma(g) + diag(k11 e_1 + k13 e_3, k31 e_1 + k33 e_3) ].
    const Material& c = s.material;
    const double w2 = s.drp_w2, m2 = 2.0 + 2.0 * w2;
    auto axis = [&](double k, double& g, double& e) {
        g = (2.0 * std::sin(k) + w2 * std::sin(2.0 * k)) / m2;
        e = 2.0 / m2 * (2.0 * (1.0 - std::cos(k)) + 0.5 * w2 * (1.0 - std::cos(2.0 * k))) - g * g;
    };
    double stiffest = 0.0;  // the isotropic operator's largest rho omega^2 over the Brillouin zone
    const int n = 48;
    for (int a = 0; a <= n; ++a)
        for (int b = 0; b <= n; ++b) {
            double g1, e1, g3, e3;
            axis(std::numbers::pi * a / n, g1, e1);
            axis(std::numbers::pi * b / n, g3, e3);
            const double d11 = c.C11 * g1 * g1 + c.C55 * g3 * g3 + kappa * (e1 + e3);
            const double d33 = c.C55 * g1 * g1 + c.C33 * g3 * g3 + kappa * (e1 + e3);
            const double d13 = (c.C13 + c.C55) * g1 * g3;
            stiffest = std::max(stiffest, 0.5 * (d11 + d33) + std::hypot(0.5 * (d11 - d33), d13));
        }
    const double checkerboard = 8.0 / m2;  // L_a(pi): the residual's symbol where g_a = 0
    auto pick = [&](double modulus) {
        const double k = 1.2 * modulus;  // 6/5: the k^6 terms of C g^2 (-k^6/15) and of k e (k^6/18) cancel
        return k * checkerboard <= stiffest ? k : kappa;
    };
    m.k11 = pick(c.C11), m.k13 = pick(c.C55), m.k31 = pick(c.C55), m.k33 = pick(c.C33);
    return m;
}

std::vector<Offset> lattice_offsets(double l0, double re_over_l0) {
    std::vector<Offset> out;
    const int R = static_cast<int>(std::floor(re_over_l0 + 1e-12));
    const double re = re_over_l0 * l0;
    for (int dk = -R; dk <= R; ++dk)
        for (int di = -R; di <= R; ++di) {
            const double r = l0 * std::sqrt(static_cast<double>(di * di + dk * dk));
            const double w = weight(r, re);
            if (w <= 0.0) continue;  // w(re) = 0: such a pair carries nothing
            out.push_back({di, dk, di * l0, dk * l0, w, w / (r * r)});
        }
    return out;
}

NeighbourList build_neighbour_list(std::span<const double> x1, std::span<const double> x3, double re) {
    const auto n = static_cast<std::int64_t>(x1.size());
    if (n >= std::int64_t{1} << 31) throw BadInput("mps: too many particles for the neighbour list");
    double lo1 = x1[0], hi1 = x1[0], lo3 = x3[0], hi3 = x3[0];
    for (std::int64_t p = 0; p < n; ++p) {
        lo1 = std::min(lo1, x1[p]), hi1 = std::max(hi1, x1[p]);
        lo3 = std::min(lo3, x3[p]), hi3 = std::max(hi3, x3[p]);
    }
    const auto c1 = static_cast<std::int64_t>((hi1 - lo1) / re) + 1;
    const auto c3 = static_cast<std::int64_t>((hi3 - lo3) / re) + 1;
    auto cell_of = [&](std::int64_t p, std::int64_t& a, std::int64_t& b) {
        a = std::min(c1 - 1, static_cast<std::int64_t>((x1[p] - lo1) / re));
        b = std::min(c3 - 1, static_cast<std::int64_t>((x3[p] - lo3) / re));
    };
    // Counting sort of the particles into cells.
    std::vector<std::int64_t> cell_start(c1 * c3 + 1, 0), order(n);
    for (std::int64_t p = 0; p < n; ++p) {
        std::int64_t a = 0, b = 0;
        cell_of(p, a, b);
        ++cell_start[b * c1 + a + 1];
    }
    std::partial_sum(cell_start.begin(), cell_start.end(), cell_start.begin());
    {
        std::vector<std::int64_t> fill(cell_start.begin(), cell_start.end() - 1);
        for (std::int64_t p = 0; p < n; ++p) {
            std::int64_t a = 0, b = 0;
            cell_of(p, a, b);
            order[fill[b * c1 + a]++] = p;
        }
    }
    NeighbourList nl;
    nl.start.assign(n + 1, 0);
    // Two sweeps (count, fill) so the CSR arrays are allocated once.
    auto visit = [&](std::int64_t p, auto&& f) {
        std::int64_t a = 0, b = 0;
        cell_of(p, a, b);
        for (std::int64_t bb = std::max<std::int64_t>(0, b - 1); bb <= std::min(c3 - 1, b + 1); ++bb)
            for (std::int64_t aa = std::max<std::int64_t>(0, a - 1); aa <= std::min(c1 - 1, a + 1); ++aa)
                for (std::int64_t e = cell_start[bb * c1 + aa]; e < cell_start[bb * c1 + aa + 1]; ++e) {
                    const std::int64_t j = order[e];
                    if (j == p) continue;
                    const double dx = x1[j] - x1[p], dz = x3[j] - x3[p];
                    const double w = weight(std::sqrt(dx * dx + dz * dz), re);
                    if (w > 0.0) f(j, dx, dz, w);
                }
    };
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        std::int64_t count = 0;
        visit(p, [&](std::int64_t, double, double, double) { ++count; });
        nl.start[p + 1] = count;
    }
    std::partial_sum(nl.start.begin(), nl.start.end(), nl.start.begin());
    const std::int64_t m = nl.start[n];
    nl.index.resize(m);
    nl.dx.resize(m), nl.dz.resize(m), nl.w.resize(m), nl.wl.resize(m);
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < n; ++p) {
        std::vector<std::pair<std::int64_t, std::array<double, 3>>> row;
        visit(p, [&](std::int64_t j, double dx, double dz, double w) { row.push_back({j, {dx, dz, w}}); });
        std::sort(row.begin(), row.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        std::int64_t e = nl.start[p];
        for (const auto& [j, v] : row) {
            nl.index[e] = static_cast<std::int32_t>(j);
            nl.dx[e] = v[0], nl.dz[e] = v[1], nl.w[e] = v[2];
            nl.wl[e] = v[2] / (v[0] * v[0] + v[1] * v[1]);
            ++e;
        }
    }
    return nl;
}

NeighbourList stencil_neighbour_list(const Stencil& st) {
    const std::int64_t n1 = st.n1, n3 = st.n3, n = n1 * n3;
    // The offsets by j = p + dk n1 + di, which for existing neighbours is the order of (dk, di).
    std::vector<Offset> by_j = st.offsets;
    std::sort(by_j.begin(), by_j.end(),
              [](const Offset& a, const Offset& b) { return a.dk != b.dk ? a.dk < b.dk : a.di < b.di; });
    bool any_banded = false;
    for (const Offset& o : by_j) any_banded = any_banded || o.banded;
    NeighbourList nl;
    nl.start.assign(n + 1, 0);
    for (std::int64_t p = 0; p < n; ++p) {
        const std::int64_t i = p % n1, k = p / n1;
        for (const Offset& o : by_j) {
            const std::int64_t ii = i + o.di, kk = k + o.dk;
            if (ii < 0 || ii >= n1 || kk < 0 || kk >= n3) continue;
            nl.index.push_back(static_cast<std::int32_t>(kk * n1 + ii));
            nl.dx.push_back(o.dx), nl.dz.push_back(o.dz), nl.w.push_back(o.w), nl.wl.push_back(o.wl);
            if (any_banded) nl.banded.push_back(o.banded ? 1 : 0);
        }
        nl.start[p + 1] = static_cast<std::int64_t>(nl.index.size());
    }
    return nl;
}

namespace {
// The fused passes' band (FusedUpdate::band = R + 1): the particles within it of a face, ascending.
std::int64_t band_of(const Stencil& st, std::vector<std::int64_t>& band) {
    int R = 0;
    for (const Offset& o : st.offsets) R = std::max({R, std::abs(o.di), std::abs(o.dk)});
    const std::int64_t D = R + 1;
    band.clear();
    for (std::int64_t k = 0; k < st.n3; ++k)
        for (std::int64_t i = 0; i < st.n1; ++i)
            if (k < D || k >= st.n3 - D || i < D || i >= st.n1 - D || st.n1 <= 2 * D) band.push_back(k * st.n1 + i);
    return D;
}
}  // namespace

namespace {
VariationalGeometry make_variational_geometry(const ModelSettings& s, const std::vector<Offset>& vo, int R);

// The composite stencil of a variational variant's interior (kernels.hpp CompositeStencil), measured
// by its unfused passes on a model lattice of (8R + 3)^2 particles with the same offsets and
// constants; none for green_lagrange (not linear), the unfused passes, or composite = false.
std::optional<CompositeStencil> interior_composite(const ModelSettings& s, const std::vector<Offset>& vo, int R,
                                                   const VariationalParams& vp) {
    if (!s.fused || !s.composite || s.kinematics != Kinematics::small_strain) return std::nullopt;
    ModelSettings m = s;
    m.n1 = m.n3 = 8 * R + 3;
    const Stencil st{m.n1, m.n3, vo};
    const VariationalGeometry g = make_variational_geometry(m, vo, R);
    const std::size_t n = static_cast<std::size_t>(m.n1 * m.n3);
    std::vector<double> y11(n), y13(n), y31(n), y33(n);
    const CompositeMeasure cm = composite_measure(R, [&](std::span<const double> u1, std::span<const double> u3,
                                                         std::span<double> a1, std::span<double> a3) {
        variational_gradient_stencil(st, vp, g, u1, u3, y11, y13, y31, y33);
        variational_force_stencil(st, vp, g, u1, u3, y11, y13, y31, y33, a1, a3);
    });
    if (!cm.ok) return std::nullopt;
    return cm.cs;
}
}  // namespace

SeedOperator::SeedOperator(NeighbourPath path, Rotation rotation, Stencil st, NeighbourList nl, Geometry g,
                           Coefficients c, std::int64_t tile_rows)
    : path_(path), rotation_(rotation), st_(std::move(st)), nl_(std::move(nl)), g_(std::move(g)), c_(c) {
    const std::size_t n = g_.n.size();
    cm1_.assign(n, 0.0), sn_.assign(n, 0.0), p1_.assign(n, 0.0), p3_.assign(n, 0.0);
    if (tile_rows > 0 && path_ == NeighbourPath::stencil) {
        // The tile buffers once, for as many threads as OpenMP may give a parallel region.
        reserve_tiles(tiles_, tile_rows, seed_tile_doubles(st_, tile_rows), omp_get_max_threads());
        band_width_ = band_of(st_, band_);
    }
}

UpdateSums SeedOperator::step(double dt, std::span<const double> u1, std::span<const double> u3,
                              std::span<double> v1, std::span<double> v3, std::span<double> un1,
                              std::span<double> un3, std::span<double> a1, std::span<double> a3, StepHook* hook) {
    if (tiles_.rows == 0) return VariantOperator::step(dt, u1, u3, v1, v3, un1, un3, a1, a3, hook);
    // The fused passes update every particle but the band; the band's a (in a1, a3) gets the
    // hook's terms, then its update.
    const FusedUpdate up{dt, v1, v3, un1, un3, band_width_};
    const UpdateSums inner = seed_fused_stencil(st_, rotation_, g_, c_, tiles_, u1, u3, a1, a3, &up);
    if (hook) hook->before_update(a1, a3);
    const UpdateSums outer = symplectic_euler_indexed(dt, band_, a1, a3, v1, v3, u1, u3, un1, un3);
    return {inner.v2 + outer.v2, inner.ua + outer.ua};
}

void SeedOperator::acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                                std::span<double> a3) {
    const RotationView rv{cm1_, sn_};
    if (path_ == NeighbourPath::stencil) {
        rotation_stencil(st_, rotation_, g_, u1, u3, rv);
        stress_stencil(st_, c_, u1, u3, cm1_, sn_, p1_, p3_);
        acceleration_stencil(st_, c_, u1, u3, cm1_, sn_, p1_, p3_, a1, a3);
    } else {
        rotation_list(nl_, rotation_, g_, u1, u3, rv);
        stress_list(nl_, c_, u1, u3, cm1_, sn_, p1_, p3_);
        acceleration_list(nl_, c_, u1, u3, cm1_, sn_, p1_, p3_, a1, a3);
    }
}

VariationalOperator::VariationalOperator(Stencil st, VariationalGeometry g, const VariationalParams& vp,
                                         FaceVolumes fv, std::int64_t tile_rows,
                                         std::optional<CompositeStencil> composite)
    : st_(std::move(st)), g_(std::move(g)), vp_(vp), fv_(std::move(fv)), composite_(std::move(composite)) {
    const std::size_t n = g_.cls.size();
    y11_.assign(n, 0.0), y13_.assign(n, 0.0), y31_.assign(n, 0.0), y33_.assign(n, 0.0);
    if (tile_rows > 0) {
        // The tile buffers once, for as many threads as OpenMP may give a parallel region.
        reserve_tiles(tiles_, tile_rows, variational_tile_doubles(st_, tile_rows), omp_get_max_threads());
        band_width_ = band_of(st_, band_);
    }
}

void VariationalOperator::acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                                       std::span<double> a3) {
    if (tiles_.rows > 0) {
        const bool face = !fv_.index.empty();
        const std::span<double> none;
        (void)variational_fused_stencil(st_, vp_, g_, tiles_, u1, u3, a1, a3, nullptr, face ? y11_ : none,
                                        face ? y13_ : none, face ? y31_ : none, face ? y33_ : none,
                                        composite_ ? &*composite_ : nullptr);
    } else {
        variational_gradient_stencil(st_, vp_, g_, u1, u3, y11_, y13_, y31_, y33_);
        variational_force_stencil(st_, vp_, g_, u1, u3, y11_, y13_, y31_, y33_, a1, a3);
    }
    if (!fv_.index.empty()) variational_face_volumes(st_, vp_, g_, fv_, u1, u3, y11_, y13_, y31_, y33_, a1, a3);
}

UpdateSums VariationalOperator::step(double dt, std::span<const double> u1, std::span<const double> u3,
                                     std::span<double> v1, std::span<double> v3, std::span<double> un1,
                                     std::span<double> un3, std::span<double> a1, std::span<double> a3,
                                     StepHook* hook) {
    if (tiles_.rows == 0) return VariantOperator::step(dt, u1, u3, v1, v3, un1, un3, a1, a3, hook);
    // The fused passes update every particle but the band; the band's a (in a1, a3) gets the face
    // volumes' correction and the hook's terms, then its update.
    const bool face = !fv_.index.empty();
    const std::span<double> none;
    const FusedUpdate up{dt, v1, v3, un1, un3, band_width_};
    const UpdateSums inner = variational_fused_stencil(st_, vp_, g_, tiles_, u1, u3, a1, a3, &up, face ? y11_ : none,
                                                       face ? y13_ : none, face ? y31_ : none, face ? y33_ : none,
                                                       composite_ ? &*composite_ : nullptr);
    if (face) variational_face_volumes(st_, vp_, g_, fv_, u1, u3, y11_, y13_, y31_, y33_, a1, a3);
    if (hook) hook->before_update(a1, a3);
    const UpdateSums outer = symplectic_euler_indexed(dt, band_, a1, a3, v1, v3, u1, u3, un1, un3);
    return {inner.v2 + outer.v2, inner.ua + outer.ua};
}

LsmpsOperator::LsmpsOperator(Stencil st, LsmpsGeometry lg, const VariationalParams& vp, FaceVolumes fv,
                             std::int64_t tile_rows)
    : st_(std::move(st)), lg_(std::move(lg)), vp_(vp), fv_(std::move(fv)) {
    y_.assign(10 * lg_.type.size(), 0.0);
    if (tile_rows > 0) {
        reserve_tiles(tiles_, tile_rows, lsmps_tile_doubles(st_, tile_rows), omp_get_max_threads());
        band_width_ = band_of(st_, band_);
    }
}

void LsmpsOperator::acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                                 std::span<double> a3) {
    if (tiles_.rows > 0) {
        (void)lsmps_fused_stencil(st_, vp_, lg_, tiles_, u1, u3, a1, a3, nullptr,
                                  fv_.index.empty() ? std::span<double>() : std::span<double>(y_));
    } else {
        lsmps_fit_stencil(st_, vp_, lg_, u1, u3, y_);
        lsmps_force_stencil(st_, vp_, lg_, u1, u3, y_, a1, a3);
    }
    if (!fv_.index.empty()) lsmps_face_volumes(st_, vp_, lg_, fv_, u1, u3, y_, a1, a3);
}

UpdateSums LsmpsOperator::step(double dt, std::span<const double> u1, std::span<const double> u3,
                               std::span<double> v1, std::span<double> v3, std::span<double> un1,
                               std::span<double> un3, std::span<double> a1, std::span<double> a3, StepHook* hook) {
    if (tiles_.rows == 0) return VariantOperator::step(dt, u1, u3, v1, v3, un1, un3, a1, a3, hook);
    const bool face = !fv_.index.empty();
    const FusedUpdate up{dt, v1, v3, un1, un3, band_width_};
    const UpdateSums inner = lsmps_fused_stencil(st_, vp_, lg_, tiles_, u1, u3, a1, a3, &up,
                                                 face ? std::span<double>(y_) : std::span<double>());
    if (face) lsmps_face_volumes(st_, vp_, lg_, fv_, u1, u3, y_, a1, a3);
    if (hook) hook->before_update(a1, a3);
    const UpdateSums outer = symplectic_euler_indexed(dt, band_, a1, a3, v1, v3, u1, u3, un1, un3);
    return {inner.v2 + outer.v2, inner.ua + outer.ua};
}

namespace {

// (V1) B_i = (sum_j W_ij r0 (x) r0)^-1 with the particle's class, and the class itself:
// interior = every offset of the stencil present (the drp's long offsets act there only).
VariationalGeometry make_variational_geometry(const ModelSettings& s, const std::vector<Offset>& vo, int R) {
    const std::int64_t n = s.n1 * s.n3;
    VariationalGeometry g;
    g.binv11.assign(n, 0.0), g.binv13.assign(n, 0.0), g.binv33.assign(n, 0.0), g.cls.assign(n, 0.0);
    bool vsingular = false;
#pragma omp parallel for schedule(static) reduction(|| : vsingular)
    for (std::int64_t p = 0; p < n; ++p) {
        const std::int64_t i = p % s.n1, k = p / s.n1;
        const bool inner = i >= R && i < s.n1 - R && k >= R && k < s.n3 - R;
        double a11 = 0.0, a13 = 0.0, a33 = 0.0;
        for (const Offset& o : vo) {
            const std::int64_t ii = i + o.di, kk = k + o.dk;
            if (ii < 0 || ii >= s.n1 || kk < 0 || kk >= s.n3 || (o.banded && !inner)) continue;
            a11 += o.wl * o.dx * o.dx, a13 += o.wl * o.dx * o.dz, a33 += o.wl * o.dz * o.dz;
        }
        const double det = a11 * a33 - a13 * a13;
        if (!(det > 1e-12 * (a11 + a33) * (a11 + a33)) || !(a11 > 0.0)) vsingular = true;
        g.binv11[p] = a33 / det, g.binv13[p] = -a13 / det, g.binv33[p] = a11 / det;
        g.cls[p] = inner ? 1.0 : 0.0;
    }
    if (vsingular) throw BadInput("mps.variant: a particle's least-squares moment matrix is singular");
    return g;
}

// (L1) M^-1 per neighbourhood type: the distances to the four faces clamped at R.
LsmpsGeometry make_lsmps_geometry(const ModelSettings& s, const std::vector<Offset>& vo, int R) {
    const std::int64_t n = s.n1 * s.n3;
    const double l0 = s.l0;
    const std::int64_t T = R + 1;
    LsmpsGeometry lg;
    lg.l0 = l0;
    lg.type.assign(n, 0);
    lg.minv.assign(static_cast<std::size_t>(25 * T * T * T * T), 0.0);
    bool lsingular = false;
    for (std::int64_t t = 0; t < T * T * T * T; ++t) {
        const std::int64_t cl = t / (T * T * T), cr = (t / (T * T)) % T, ct = (t / T) % T, cb = t % T;
        Eigen::Matrix<double, 5, 5> M = Eigen::Matrix<double, 5, 5>::Zero();
        for (const Offset& o : vo) {
            if (o.di < -cl || o.di > cr || o.dk < -ct || o.dk > cb) continue;
            Eigen::Matrix<double, 5, 1> phi;
            phi << o.dx, o.dz, 0.5 * o.dx * o.dx / l0, o.dx * o.dz / l0, 0.5 * o.dz * o.dz / l0;
            M += o.wl * phi * phi.transpose();
        }
        Eigen::JacobiSVD<Eigen::Matrix<double, 5, 5>> svd(M);
        const auto sv = svd.singularValues();
        if (!(sv(4) > 1e-10 * sv(0))) continue;  // left zero: refused below if a particle has it
        const Eigen::Matrix<double, 5, 5> Mi = M.inverse();
        for (int a = 0; a < 5; ++a)
            for (int b = 0; b < 5; ++b) lg.minv[static_cast<std::size_t>(25 * t + 5 * a + b)] = Mi(a, b);
    }
    for (std::int64_t p = 0; p < n; ++p) {
        const std::int64_t i = p % s.n1, k = p / s.n1;
        const std::int64_t cl = std::min<std::int64_t>(i, R), cr = std::min<std::int64_t>(s.n1 - 1 - i, R);
        const std::int64_t ct = std::min<std::int64_t>(k, R), cb = std::min<std::int64_t>(s.n3 - 1 - k, R);
        const std::int64_t t = ((cl * T + cr) * T + ct) * T + cb;
        lg.type[p] = static_cast<std::int32_t>(t);
        const double* mt = lg.minv.data() + 25 * t;
        if (mt[0] == 0.0 && mt[6] == 0.0) lsingular = true;
    }
    if (lsingular)
        throw BadInput("mps.re_over_l0: a particle's second-order least-squares matrix is singular (lsmps "
                       "needs re >= 2 l0 with faces at least 3 particles apart)");
    return lg;
}

}  // namespace

Operator::Operator(const ModelSettings& s) : s_(s) {
    if (s.n1 < 2 || s.n3 < 2) throw BadInput("mps.spacing: fewer than 2 particles along a side");
    const std::int64_t n = size();
    const double l0 = s.l0, re = s.re_over_l0 * l0;
    x1_.resize(n), x3_.resize(n);
    std::mt19937_64 rng(s.seed);
    std::uniform_real_distribution<double> jit(-1.0, 1.0);
    for (std::int64_t k = 0; k < s.n3; ++k)
        for (std::int64_t i = 0; i < s.n1; ++i) {
            const std::int64_t p = k * s.n1 + i;
            x1_[p] = lattice_position(s.boundary, i, l0);
            x3_[p] = lattice_position(s.boundary, k, l0);
            if (s.jitter > 0.0) {
                x1_[p] += s.jitter * l0 * jit(rng);
                x3_[p] += s.jitter * l0 * jit(rng);
            }
        }
    if (s.boundary == Boundary::face && s.variant == Variant::seed)
        throw BadInput("mps.boundary: \"face\" needs a variational variant (mps.variant = corrected, lsmps or drp); "
                       "the seed keeps its cell lattice");
    if (s.path == NeighbourPath::stencil && s.jitter > 0.0)
        throw BadInput("mps.neighbours: \"stencil\" needs the unjittered lattice (mps.jitter = 0)");
    if (s.variant != Variant::seed && s.path != NeighbourPath::stencil)
        throw BadInput(std::string("mps.variant: \"") + to_string(s.variant) +
                       "\" runs on the stencil path only (unjittered lattice, mps.neighbours = auto or stencil)");

    const std::vector<Offset> offsets = lattice_offsets(l0, s.re_over_l0);
    n0_interior_ = 0.0;
    for (const Offset& o : offsets) n0_interior_ += o.w;
    Stencil st{s.n1, s.n3, offsets};
    NeighbourList nl;
    if (s.path == NeighbourPath::list) nl = build_neighbour_list(x1_, x3_, re);

    // (S2) n_i and A_i on the initial configuration, from whichever structure the step uses (every
    // variant: n0 is reported for all).
    Geometry g;
    g.kinematics = s.kinematics;
    g.n.assign(n, 0.0), g.ainv11.assign(n, 0.0), g.ainv13.assign(n, 0.0), g.ainv33.assign(n, 0.0);
    bool singular = false;
#pragma omp parallel for schedule(static) reduction(|| : singular)
    for (std::int64_t p = 0; p < n; ++p) {
        double sw = 0.0, a11 = 0.0, a13 = 0.0, a33 = 0.0;
        auto add = [&](double dx, double dz, double w) {
            sw += w, a11 += w * dx * dx, a13 += w * dx * dz, a33 += w * dz * dz;
        };
        if (s.path == NeighbourPath::list) {
            for (std::int64_t e = nl.start[p]; e < nl.start[p + 1]; ++e) add(nl.dx[e], nl.dz[e], nl.w[e]);
        } else {
            const std::int64_t i = p % s.n1, k = p / s.n1;
            for (const Offset& o : offsets) {
                const std::int64_t ii = i + o.di, kk = k + o.dk;
                if (ii >= 0 && ii < s.n1 && kk >= 0 && kk < s.n3) add(o.dx, o.dz, o.w);
            }
        }
        const double det = a11 * a33 - a13 * a13;
        if (!(det > 1e-12 * (a11 + a33) * (a11 + a33))) singular = true;
        g.n[p] = sw;
        g.ainv11[p] = a33 / det, g.ainv13[p] = -a13 / det, g.ainv33[p] = a11 / det;
    }
    if (singular && s.rotation == Rotation::polar)
        throw BadInput("mps.re_over_l0: a particle's neighbourhood does not span the plane (A_i singular)");
    n0_mean_ = std::accumulate(g.n.begin(), g.n.end(), 0.0) / static_cast<double>(n);
    n0_ = s.n0_interior ? n0_interior_ : n0_mean_;

    const Material& m = s.material;
    if (s.variant == Variant::seed) {
        Coefficients c;
        c.div_scale = 2.0 / n0_;
        c.acc_scale = 4.0 / (n0_ * m.rho);
        c.q11 = m.C11 - 2.0 * m.C55;
        c.q13 = m.C13;
        c.q33 = m.C33 - 2.0 * m.C55;
        c.c55x2 = 2.0 * m.C55;
        c.rotation = s.rotation;
        op_ = std::make_unique<SeedOperator>(s.path, s.rotation, std::move(st), std::move(nl), std::move(g), c,
                                             s.fused ? (s.tile_rows > 0 ? s.tile_rows : kDefaultTileRows) : 0);
        return;
    }
    const std::vector<Offset> vo = variant_offsets(s);
    int R = 0;
    for (const Offset& o : vo) R = std::max({R, std::abs(o.di), std::abs(o.dk)});
    VariationalGeometry vg = make_variational_geometry(s, vo, R);  // lsmps: the check only
    double m2 = 0.0;  // (V4) m2 = sum_o W_o dx_o^2 of the interior stencil
    for (const Offset& o : vo) m2 += o.wl * o.dx * o.dx;
    VariationalParams vp;
    vp.C11 = m.C11, vp.C13 = m.C13, vp.C33 = m.C33, vp.C55 = m.C55;
    vp.inv_rho = 1.0 / m.rho;
    vp.kinematics = s.kinematics;
    vp.two_c = variant_kappa(s) / m2;  // 2c = kappa / m2 (V4, V5)
    const AxisModuli am = axis_moduli(s);
    vp.two_c11 = am.k11 / m2, vp.two_c13 = am.k13 / m2, vp.two_c31 = am.k31 / m2, vp.two_c33 = am.k33 / m2;
    st.offsets = vo;
    fv_ = face_volumes(s);
    if (s.variant == Variant::lsmps)
        op_ = std::make_unique<LsmpsOperator>(std::move(st), make_lsmps_geometry(s, vo, R), vp, fv_,
                                              s.fused ? (s.tile_rows > 0 ? s.tile_rows : kDefaultTileRows) : 0);
    else
        op_ = std::make_unique<VariationalOperator>(std::move(st), std::move(vg), vp, fv_,
                                                    s.fused ? (s.tile_rows > 0 ? s.tile_rows : kDefaultTileRows) : 0,
                                                    interior_composite(s, vo, R, vp));
}

std::int64_t Operator::n_pairs() const {
    if (s_.path == NeighbourPath::list) return list().start.back();
    std::int64_t c = 0;
    for (const Offset& o : stencil().offsets) c += (s_.n1 - std::abs(o.di)) * (s_.n3 - std::abs(o.dk));
    return c;
}

namespace {
template <class T>
const T& variant_as(const VariantOperator& op, const char* what) {
    if (const auto* t = dynamic_cast<const T*>(&op)) return *t;
    throw std::logic_error(std::string("mps: ") + what + " of an operator of another variant");
}
}  // namespace

const SeedOperator& Operator::seed() const { return variant_as<SeedOperator>(*op_, "the seed's state"); }

const VariationalParams& Operator::variational() const {
    if (const auto* l = dynamic_cast<const LsmpsOperator*>(op_.get())) return l->params();
    return variant_as<VariationalOperator>(*op_, "variational parameters").params();
}

const VariationalGeometry& Operator::variational_geometry() const {
    return variant_as<VariationalOperator>(*op_, "the variational geometry").geometry();
}

const CompositeStencil* Operator::variational_composite() const {
    const auto* v = dynamic_cast<const VariationalOperator*>(op_.get());
    return v && v->composite() ? &*v->composite() : nullptr;
}

const LsmpsGeometry& Operator::lsmps_geometry() const {
    return variant_as<LsmpsOperator>(*op_, "the lsmps geometry").geometry();
}

double bytes_per_particle(const ModelSettings& s) {
    // u, v, a (6), rotation and stress (4), n and A^-1 (4), initial positions (2).
    double b = 16.0 * 8.0;
    if (s.variant == Variant::lsmps) b += 10.5 * 8.0;  // Y (10), type
    else if (s.variant != Variant::seed) b += 8.0 * 8.0;  // B (3), class, Y (4)
    if (s.path == NeighbourPath::list) {
        const double pairs = 3.14159265358979 * s.re_over_l0 * s.re_over_l0 + 4.0;
        b += pairs * (4.0 + 4.0 * 8.0) * 1.5;  // CSR entry; 1.5 for the build's temporaries
    }
    return b;
}

Interpolator make_interpolator(const Operator& op, std::span<const double> px1,
                               std::span<const double> px3) {
    const ModelSettings& s = op.settings();
    Interpolator it;
    it.start.push_back(0);
    if (s.jitter == 0.0) {
        // Bilinear on the particle lattice: nodes at ((i + 1/2) l0, (k + 1/2) l0), clamped
        // (constant) over the half spacing between the outer row and the face; on the face
        // lattice nodes at (i l0, k l0), the faces included.
        const double o = lattice_position(s.boundary, 0, s.l0);
        const RegularGrid grid{o, o, s.l0, s.l0, s.n1, s.n3};
        for (std::size_t q = 0; q < px1.size(); ++q) {
            const BilinearStencil b = grid.stencil(px1[q], px3[q]);
            for (int e = 0; e < 4; ++e) {
                it.index.push_back(b.index[e]);
                it.weight.push_back(b.weight[e]);
            }
            it.start.push_back(static_cast<std::int64_t>(it.index.size()));
        }
        return it;
    }
    // Weighted least squares fit of a linear field a + b (x - x_q) to the particles within re of
    // the point, weight (1 - (r/re)^2)^2 (smooth and finite at r = 0, unlike (S1)); the value at
    // x_q is then a fixed linear combination of particle values.
    const double re = s.re_over_l0 * s.l0;
    const auto R = static_cast<std::int64_t>(std::ceil(s.re_over_l0)) + 1;
    for (std::size_t q = 0; q < px1.size(); ++q) {
        const auto ic = static_cast<std::int64_t>(std::floor(px1[q] / s.l0));
        const auto kc = static_cast<std::int64_t>(std::floor(px3[q] / s.l0));
        std::vector<std::pair<std::int64_t, Eigen::Vector3d>> cand;
        std::vector<double> wts;
        Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
        for (std::int64_t k = std::max<std::int64_t>(0, kc - R); k <= std::min(s.n3 - 1, kc + R); ++k)
            for (std::int64_t i = std::max<std::int64_t>(0, ic - R); i <= std::min(s.n1 - 1, ic + R); ++i) {
                const std::int64_t p = k * s.n1 + i;
                const double dx = op.x1()[p] - px1[q], dz = op.x3()[p] - px3[q];
                const double r2 = (dx * dx + dz * dz) / (re * re);
                if (r2 >= 1.0) continue;
                const double w = (1.0 - r2) * (1.0 - r2);
                const Eigen::Vector3d phi(1.0, dx / s.l0, dz / s.l0);
                M += w * phi * phi.transpose();
                cand.push_back({p, phi});
                wts.push_back(w);
            }
        const Eigen::Vector3d row = M.inverse().row(0).transpose();
        for (std::size_t e = 0; e < cand.size(); ++e) {
            it.index.push_back(cand[e].first);
            it.weight.push_back(wts[e] * row.dot(cand[e].second));
        }
        it.start.push_back(static_cast<std::int64_t>(it.index.size()));
    }
    return it;
}

}  // namespace wave::mps
