// Plane-wave (Fourier) analysis of an MPS operator read off the real kernels: the
// interior symbol D(k) (a_c = -D(k) u_c for a plane wave, at the centre particle of a lattice far
// enough from every face for the chained neighbour passes), its phase-velocity errors against
// the Christoffel equation, and the interior stability limit max_k omega over the Brillouin zone.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mps/model.hpp"

namespace wave::mps {

class PlaneWaveSymbol {
public:
    // A 17 x 17 lattice of the settings' variant, material, re (n0 = interior for the seed).
    explicit PlaneWaveSymbol(ModelSettings s);
    // D(k) (row-major 2 x 2, symmetrised) at wavevector (k1, k3) in 1/m; imag_norm receives |Im D|.
    std::array<double, 4> symbol(double k1, double k3, double* imag_norm = nullptr);
    // omega^2 (ascending) of D(k) / rho.
    std::array<double, 2> omega2(double k1, double k3);
    // omega^2 of the exact (Christoffel) operator, ascending.
    std::array<double, 2> exact_omega2(double k1, double k3) const;
    // Phase-velocity errors (S, P) = omega_h / omega - 1 at `ppw` particles per wavelength and
    // direction phi (radians from x1).
    std::array<double, 2> phase_error(double ppw, double phi);
    // dt_max = 2 / max omega over the Brillouin zone (m x m samples of [0, pi/l0]^2), in l0 / c_P
    // with c_P = sqrt(C11 / rho).
    double interior_limit(int m = 48);
    [[nodiscard]] const ModelSettings& settings() const { return s_; }

private:
    ModelSettings s_;
    std::unique_ptr<Operator> op_;
    std::vector<double> u1_, u3_, a1_, a3_;
    std::size_t centre_ = 0;
};

// The Fourier table of a variant as JSON text: phase errors of P and S against particles per
// wavelength and direction, the worst direction, the interior stability limit.
std::string fourier_table_json(const ModelSettings& s, const std::string& material_name);

}  // namespace wave::mps
