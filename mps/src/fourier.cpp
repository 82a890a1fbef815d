#include "mps/fourier.hpp"

#include <omp.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

namespace wave::mps {

PlaneWaveSymbol::PlaneWaveSymbol(ModelSettings s) : s_(std::move(s)) {
    s_.n1 = s_.n3 = 17;
    s_.path = NeighbourPath::stencil;
    s_.jitter = 0.0;
    s_.n0_interior = true;  // the seed's interior operator (the variants have no n0)
    op_ = std::make_unique<Operator>(s_);
    const auto n = static_cast<std::size_t>(op_->size());
    u1_.resize(n), u3_.resize(n), a1_.resize(n), a3_.resize(n);
    centre_ = 8 * 17 + 8;
}

std::array<double, 4> PlaneWaveSymbol::symbol(double k1, double k3, double* imag_norm) {
    // 1e-5 l0: the geometric non-linearity (rotation, Green-Lagrange) is ~1e-5 relative; the
    // cos and sin inputs give the real and imaginary parts of D.
    const double eps = 1e-5 * s_.l0;
    const double xc = op_->x1()[centre_], zc = op_->x3()[centre_];
    Eigen::Matrix2d re, im;
    for (int m = 0; m < 2; ++m)
        for (int part = 0; part < 2; ++part) {
            for (std::size_t p = 0; p < u1_.size(); ++p) {
                const double ph = k1 * (op_->x1()[p] - xc) + k3 * (op_->x3()[p] - zc);
                const double f = eps * (part == 0 ? std::cos(ph) : std::sin(ph));
                u1_[p] = m == 0 ? f : 0.0;
                u3_[p] = m == 1 ? f : 0.0;
            }
            op_->acceleration(u1_, u3_, a1_, a3_);
            Eigen::Matrix2d& M = part == 0 ? re : im;
            M(0, m) = -a1_[centre_] / eps * s_.material.rho;
            M(1, m) = -a3_[centre_] / eps * s_.material.rho;
        }
    if (imag_norm) *imag_norm = im.norm() / std::max(re.norm(), 1e-300);
    const Eigen::Matrix2d d = 0.5 * (re + re.transpose());
    return {d(0, 0), d(0, 1), d(1, 0), d(1, 1)};
}

std::array<double, 2> PlaneWaveSymbol::omega2(double k1, double k3) {
    const auto d = symbol(k1, k3);
    Eigen::Matrix2d m;
    m << d[0], d[1], d[2], d[3];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(m / s_.material.rho);
    return {es.eigenvalues()(0), es.eigenvalues()(1)};
}

std::array<double, 2> PlaneWaveSymbol::exact_omega2(double k1, double k3) const {
    const Material& c = s_.material;
    Eigen::Matrix2d g;
    g << c.C11 * k1 * k1 + c.C55 * k3 * k3, (c.C13 + c.C55) * k1 * k3, (c.C13 + c.C55) * k1 * k3,
        c.C55 * k1 * k1 + c.C33 * k3 * k3;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(g / c.rho);
    return {es.eigenvalues()(0), es.eigenvalues()(1)};
}

std::array<double, 2> PlaneWaveSymbol::phase_error(double ppw, double phi) {
    const double k = 2.0 * std::numbers::pi / (ppw * s_.l0);
    const auto h = omega2(k * std::cos(phi), k * std::sin(phi));
    const auto e = exact_omega2(k * std::cos(phi), k * std::sin(phi));
    return {std::sqrt(std::max(h[0], 0.0) / e[0]) - 1.0, std::sqrt(std::max(h[1], 0.0) / e[1]) - 1.0};
}

double PlaneWaveSymbol::interior_limit(int m) {
    double wmax2 = 0.0;
    for (int a = 0; a <= m; ++a)
        for (int b = 0; b <= m; ++b) {  // the whole quarter: orthotropic symbols have no diagonal symmetry
            const double k1 = std::numbers::pi / s_.l0 * a / m, k3 = std::numbers::pi / s_.l0 * b / m;
            wmax2 = std::max(wmax2, omega2(k1, k3)[1]);
        }
    const double cP = std::sqrt(s_.material.C11 / s_.material.rho);
    return 2.0 / std::sqrt(wmax2) * cP / s_.l0;
}

std::string fourier_table_json(const ModelSettings& s, const std::string& material_name) {
    PlaneWaveSymbol sym(s);
    const std::vector<double> ppws{4, 5, 6, 8, 10, 12, 15, 20, 30, 40, 60};
    const int ndir = 12;  // 0 .. 90 degrees in 7.5-degree steps (13 directions)
    std::ostringstream o;
    o.precision(6);
    o << "{\"variant\": \"" << to_string(s.variant) << "\", \"material\": \"" << material_name << "\", "
      << "\"material_constants\": {\"rho\": " << s.material.rho << ", \"C11\": " << s.material.C11
      << ", \"C13\": " << s.material.C13 << ", \"C33\": " << s.material.C33 << ", \"C55\": " << s.material.C55
      << "}, \"re_over_l0\": " << s.re_over_l0;
    if (s.variant != Variant::seed) o << ", \"kappa\": " << variant_kappa(s);
    if (s.variant == Variant::drp) o << ", \"drp_w2\": " << s.drp_w2;
    o << ", \"definition\": \"phase velocity error omega_h/omega - 1 of the interior symbol read off the "
         "kernels (17 x 17 lattice, centre particle), S = lower and P = upper branch; semi-discrete (no "
         "time-stepping error)\", \"directions_deg\": [";
    for (int d = 0; d <= ndir; ++d) o << (d ? ", " : "") << 90.0 * d / ndir;
    o << "], \"rows\": [";
    for (std::size_t a = 0; a < ppws.size(); ++a) {
        std::vector<double> es, ep;
        double ws = 0.0, wp = 0.0, ds = 0.0, dp = 0.0;
        for (int d = 0; d <= ndir; ++d) {
            const double phi = std::numbers::pi / 2 * d / ndir;
            const auto e = sym.phase_error(ppws[a], phi);
            es.push_back(e[0]), ep.push_back(e[1]);
            if (std::abs(e[0]) > std::abs(ws)) ws = e[0], ds = 90.0 * d / ndir;
            if (std::abs(e[1]) > std::abs(wp)) wp = e[1], dp = 90.0 * d / ndir;
        }
        o << (a ? ", " : "") << "{\"ppw\": " << ppws[a] << ", \"S\": [";
        for (std::size_t i = 0; i < es.size(); ++i) o << (i ? ", " : "") << es[i];
        o << "], \"P\": [";
        for (std::size_t i = 0; i < ep.size(); ++i) o << (i ? ", " : "") << ep[i];
        o << "], \"worst_S\": " << ws << ", \"worst_S_deg\": " << ds << ", \"worst_P\": " << wp
          << ", \"worst_P_deg\": " << dp << "}";
    }
    o << "], \"interior_limit_dt_cP_over_l0\": " << sym.interior_limit(32) << "}\n";
    return o.str();
}

}  // namespace wave::mps
