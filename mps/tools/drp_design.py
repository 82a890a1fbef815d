#!/usr/bin/python3
"""Design of the MPS `drp` variant from the closed-form interior symbol.

The variational operators (mps/include/mps/kernels.hpp, V1-V5) have, on the unbounded lattice,
    rho omega^2 = eig[ Gamma(g(k)) ] + kappa (L(k) - |g(k)|^2)
with pair weights W_o, m2 = sum_o W_o dx_o^2, gradient symbol g(k) = (1/m2) sum_o W_o sin(k.r_o) r_o,
stencil Laplacian L(k) = (2/m2) sum_o W_o (1 - cos k.r_o), Gamma the Christoffel matrix of C.
(The C++ test MpsVariants.FourierTableMatchesClosedForm checks the kernels against it.)

drp stencil: the axis offsets at l0 (weight 1) and 2 l0 (weight w2), no diagonals: 8 neighbours.
At w2 = -1/4 the gradient is the fourth-order central difference; kappa then only enters at
O(k^6). The time step adds its own error: the leap-frog's omega_num = (2/dt) asin(omega dt / 2).
The optimisation (stated): minimise over (w2, kappa/C55)
    max over ppw in [8, 60], directions 0..90 deg, both branches of |e(ppw)| / ppw,
e the phase-velocity error of the fully discrete scheme at the scenes' courant 0.5
(dt = 0.5 x 0.99 x the interior limit), for isotropic lambda = mu. |e|/ppw is the phase error
accumulated per unit distance, so the objective weights each wavelength by how much it costs at a
receiver a fixed distance away. Usage: drp_design.py [--optimise] [--check] [--check-axis]
"""
from __future__ import annotations

import sys

import numpy as np


def christoffel(C, k):
    C11, C13, C33, C55 = C
    k1, k3 = k
    return np.array([[C11 * k1 * k1 + C55 * k3 * k3, (C13 + C55) * k1 * k3],
                     [(C13 + C55) * k1 * k3, C55 * k1 * k1 + C33 * k3 * k3]])


def seed_weight_offsets(re=2.1):
    """(dx, dz, W) of the corrected variant: the seed's (S1) weight over |r0|^2, l0 = 1."""
    out = []
    R = int(np.floor(re + 1e-12))
    for dk in range(-R, R + 1):
        for di in range(-R, R + 1):
            r = np.hypot(di, dk)
            if 0 < r <= re and re / r - 1 > 0:
                out.append((di, dk, (re / r - 1) / r ** 2))
    return out


def drp_offsets(w2):
    out = [(dx, dz, 1.0) for dx, dz in ((1, 0), (-1, 0), (0, 1), (0, -1))]
    out += [(dx, dz, w2 / 4.0) for dx, dz in ((2, 0), (-2, 0), (0, 2), (0, -2))]
    return out


def symbol(C, k, offs, kappa):
    m2 = sum(W * dx * dx for dx, dz, W in offs)
    g = sum(W * np.sin(k[0] * dx + k[1] * dz) * np.array([dx, dz]) for dx, dz, W in offs) / m2
    L = 2.0 / m2 * sum(W * (1 - np.cos(k[0] * dx + k[1] * dz)) for dx, dz, W in offs)
    return christoffel(C, g) + kappa * (L - g @ g) * np.eye(2)


def symbol_axis(C, k, w2, K):
    """drp's symbol with one stabilisation modulus per component and axis, K = (k11, k13, k31, k33)
    (k<C><A>: component C along axis A; mps/include/mps/model.hpp AxisModuli): per axis a the
    residual e_a = L_a - g_a^2 of that axis's pairs, rho omega^2 = eig[Gamma(g) + diag(k11 e_1 +
    k13 e_3, k31 e_1 + k33 e_3)]. All four equal kappa: symbol(C, k, drp_offsets(w2), kappa)."""
    m2 = 2 + 2 * w2

    def axis(kk):
        g = (2 * np.sin(kk) + w2 * np.sin(2 * kk)) / m2
        return g, 2 / m2 * (2 * (1 - np.cos(kk)) + 0.5 * w2 * (1 - np.cos(2 * kk))) - g * g

    (g1, e1), (g3, e3) = axis(k[0]), axis(k[1])
    k11, k13, k31, k33 = K
    return christoffel(C, (g1, g3)) + np.diag([k11 * e1 + k13 * e3, k31 * e1 + k33 * e3])


def axis_moduli(C, w2, kappa, n=48):
    """The rule of model.cpp axis_moduli: 6/5 of the axis wave's modulus (C11, C55 along x1; C55,
    C33 along x3), kept at kappa where the checkerboard mode (8 / m2 times it) would be stiffer than
    the isotropic operator's stiffest mode."""
    iso = (kappa,) * 4
    stiffest = max(np.linalg.eigvalsh(symbol_axis(C, np.pi * np.array([a, b]) / n, w2, iso))[-1]
                   for a in range(n + 1) for b in range(n + 1))
    pick = lambda modulus: 1.2 * modulus if 1.2 * modulus * 8 / (2 + 2 * w2) <= stiffest else kappa
    C11, C13, C33, C55 = C
    return pick(C11), pick(C55), pick(C55), pick(C33)


def phase_errors_axis(C, w2, K, ppw, phi):
    """(S, P) semi-discrete phase-velocity errors of symbol_axis."""
    kk = 2 * np.pi / ppw
    k = kk * np.array([np.cos(phi), np.sin(phi)])
    w = np.sqrt(np.maximum(np.linalg.eigvalsh(symbol_axis(C, k, w2, K)), 0))
    return w / np.sqrt(np.linalg.eigvalsh(christoffel(C, k))) - 1


CFRP = (125.5 / 6.5, 8.0 / 6.5, 15.1 / 6.5, 1.0)  # cfrp_plate in units of C55


def check_axis(w2, a):
    """The numbers test_mps_variants asserts for drp's axis moduli on CFRP (semi-discrete, %)."""
    K = axis_moduli(CFRP, w2, a * CFRP[3])
    print("cfrp axis moduli / C55: k11 %.4f k13 %.4f k31 %.4f k33 %.4f" % K)
    for ppw in (10, 20):
        e = [phase_errors_axis(CFRP, w2, K, ppw, phi) for phi in (0.0, np.pi / 4, np.pi / 2)]
        print(f"drp/axis  {ppw:2d} ppw: S {100 * e[0][0]:+.4f} / {100 * e[1][0]:+.4f} / {100 * e[2][0]:+.4f}, "
              f"P {100 * e[0][1]:+.4f} / {100 * e[1][1]:+.4f} / {100 * e[2][1]:+.4f}  (x1 / 45 deg / x3, %)")


def omega2(C, k, offs, kappa, rho=1.0):
    return np.linalg.eigvalsh(symbol(C, k, offs, kappa)) / rho


def phase_errors(C, offs, kappa, ppw, phi, nu=None):
    """(S, P) phase-velocity errors; nu = c_P dt / l0 adds the leap-frog's error (None: semi-discrete)."""
    kk = 2 * np.pi / ppw
    k = kk * np.array([np.cos(phi), np.sin(phi)])
    w = np.sqrt(np.maximum(omega2(C, k, offs, kappa), 0))
    if nu is not None:
        dt = nu / np.sqrt(C[0])
        w = 2 / dt * np.arcsin(np.minimum(1.0, w * dt / 2))
    return w / np.sqrt(np.linalg.eigvalsh(christoffel(C, k))) - 1


def interior_limit(C, offs, kappa, m=24):
    wmax = max(omega2(C, np.pi * np.array([a, b]) / m, offs, kappa)[-1]
               for a in range(m + 1) for b in range(m + 1))
    return 2 / np.sqrt(wmax) * np.sqrt(C[0])


LAMBDA_MU = (3.0, 1.0, 3.0, 1.0)
BAND = np.array([8, 10, 12, 15, 20, 25, 30, 40, 50, 60.0])
PHIS = np.linspace(0, np.pi / 2, 7)


def objective(p, C=LAMBDA_MU, courant=0.5):
    w2, a = p
    offs = drp_offsets(w2)
    nu = courant * 0.99 * interior_limit(C, offs, a * C[3], 12)
    return max(np.abs(phase_errors(C, offs, a * C[3], ppw, phi, nu)).max() / ppw for ppw in BAND for phi in PHIS)


def optimise():
    import scipy.optimize as so
    grid = min((objective([w2, a]), w2, a) for w2 in np.linspace(-0.27, -0.22, 11) for a in (0.5, 1.0, 1.5, 2.0))
    r = so.minimize(objective, x0=[grid[1], grid[2]], method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-9})
    return r.x, r.fun


def check(w2, a):
    """The numbers test_mps_variants asserts (lambda = mu, semi-discrete, %)."""
    C = LAMBDA_MU
    for name, offs, kap in (("corrected", seed_weight_offsets(), 2.0 * C[3]), ("drp", drp_offsets(w2), a * C[3])):
        for ppw in (10, 20):
            e0 = phase_errors(C, offs, kap, ppw, 0.0)
            e45 = phase_errors(C, offs, kap, ppw, np.pi / 4)
            print(f"{name:9s} {ppw:2d} ppw: S {100 * e0[0]:+.4f} / {100 * e45[0]:+.4f}, "
                  f"P {100 * e0[1]:+.4f} / {100 * e45[1]:+.4f}  (x1 / 45 deg, %)")
        print(f"{name:9s} interior limit {interior_limit(C, offs, kap, 24):.4f} l0/c_P")


if __name__ == "__main__":
    W2, A = -0.2496, 1.331   # the values mps/include/mps/model.hpp holds (kDrpW2, kDrpKappaOverC55)
    if "--optimise" in sys.argv:
        (W2, A), f = optimise()
        print(f"optimum: w2 = {W2:.4f}, kappa = {A:.3f} C55, objective {f:.3e}")
    if "--check" in sys.argv or len(sys.argv) == 1:
        check(W2, A)
    if "--check-axis" in sys.argv or len(sys.argv) == 1:
        check_axis(W2, A)
