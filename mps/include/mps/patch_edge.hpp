// How the lattice meets a displacement patch's edges (mps/README.md "Patch edge"; issue "the MPS at
// the truth"; docs/mps_variants.md "The patch edges").
//
// Measured: with every face particle whose centre lies on the patch prescribed (u3 = s(t)), the
// discrete patch acts as one of width w + l0 (the edge half-way between the last prescribed and the
// first free particle, l0/2 outside the scene's edge when an edge falls on a particle); with the edge
// particles free, as one of width w - l0. That O(l0) error of the source dominates the variants'
// error on the seed's plates (drp/face, steel_plate, 0.1 mm: 2.9 % at A, 5.4 % at C against the
// exact solution). The treatment here puts the edge where the scene has it: the particle nearest an
// edge is free but tied to s(t) by a spring k (S15 through a penalty: a conservative force
// k (s(t) - u3) on it), k between 0 (the edge l0/2 inside the particle) and infinity (l0/2 outside).
//
// The edge position a spring gives is a property of the lattice next to an edge (self-similar in
// l0: an O(l0) inner problem), so k is calibrated once per operator and material on a small model
// lattice, from the MPS itself (no reference solution): the same pulse from a patch with its edge
// particles prescribed (P), free (F) and sprung (K); the edge fraction of K is
//     e = <K - (P + F)/2, P - F> / <P - F, P - F> + 1/2      (0: F's edge, 1: P's edge)
// over the whole displacement field and every step. A particle a distance d outside the edge
// (|x - c| = b + d, |d| < l0/2) needs e = 1/2 - d/l0. Measured on steel, drp/face, the scene at
// 0.1 mm: e(k) = k / (k + k0) to 1 % over e = 0.29 ... 0.76 (a spring in series with the lattice),
// k0 = 0.62 C33; CFRP 0.85 C33. So k = k0 e / (1 - e), k0 from the calibration.
#pragma once

#include <cstdint>
#include <vector>

#include "mps/model.hpp"

namespace wave::mps {

// The calibration of k0 (in units of the material's C33) for an operator, lattice and material.
struct PatchEdgeCalibration {
    double k0_over_c33 = 0.0;
    double trial_over_c33[2] = {0.0, 0.0};  // the two trial springs
    double trial_fraction[2] = {0.0, 0.0};  // their edge fractions e
    std::int64_t n1 = 0, n3 = 0, steps = 0;  // the model lattice and the steps of each run
};

// The model problem of the calibration (in units of l0 and of the slower wave speed).
struct EdgeModel {
    std::int64_t half_width = 96;        // the lattice: 2 half_width by half_width cells
    std::int64_t patch_half_width = 12;  // the patch's edges on particles this far from the centre
    double period = 16.0;                // T = period l0 / c_slow
    double travel = 40.0;                // the end: T + travel l0 / sqrt(C33 / rho)
};
// The edge fractions e of two springs k_a, k_b (over C33) on that model (see the header comment).
struct EdgeFractions {
    double e[2] = {0.0, 0.0};
    std::int64_t n1 = 0, n3 = 0, steps = 0;
};
[[nodiscard]] EdgeFractions edge_fractions(const ModelSettings& like, const EdgeModel& model, double k_a, double k_b);

// The model: a lattice of `like`'s operator, boundary and material (small_strain), 2 P + 1 by P + 1
// particles (P = 96), a uniform patch of half-width 12 l0 centred on the top face with its edges on
// particles, a raised cosine of period 16 l0 / c (c the slower of sqrt(C55 / rho), sqrt(C33 / rho)),
// run to T + 40 l0 / sqrt(C33 / rho) at half the model's stable step. Two trial springs; k0 where k (1 - e) / e, linear in e between them, meets
// e = 1/2. Deterministic.
[[nodiscard]] PatchEdgeCalibration calibrate_patch_edge(const ModelSettings& like);

// What a top-row particle at x1 does under a uniform patch [c - b, c + b] on a lattice of spacing l0.
struct PatchEdgeRole {
    enum Kind { prescribed, spring, free } kind = free;
    double fraction = 0.0;  // spring: the edge fraction e it must give (0 < e < kMaxSpringFraction)
};
// e = 1/2 - d / l0 with d = |x - c| - b: e <= 0 free, a spring for 0 < e < kMaxSpringFraction,
// prescribed from kMaxSpringFraction on (a stiffer spring, k >= 3 k0, would shorten the stable
// step); each bound within 1e-9, so that a tie does not fall to rounding.
inline constexpr double kMaxSpringFraction = 0.75;
[[nodiscard]] PatchEdgeRole patch_edge_role(double x1, double center, double half_width, double l0);

// k / C33 for an edge fraction e: k0 e / (1 - e).
[[nodiscard]] inline double spring_over_c33(double k0_over_c33, double e) { return k0_over_c33 * e / (1.0 - e); }

}  // namespace wave::mps
