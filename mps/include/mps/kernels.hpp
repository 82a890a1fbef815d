// The MPS step of formulation.md §2 as kernels over spans of particle data (structure of arrays).
// Each kernel is one pass over the particles: no state, no I/O, no allocation. Two neighbour
// paths implement the same arithmetic: a fixed stencil of lattice offsets (the unjittered
// lattice; the faces are handled by restricting each offset to the columns and rows where its
// neighbour exists) and a general CSR neighbour list (cell lists, any particle set).
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace wave::mps {

// The numerics version of these kernels: raise it with any change that moves results beyond
// the regression tier (what it decides: wave::SolverDescription::numerics_version).
// Covers every variant (seed, corrected, lsmps, drp) and neighbour path.
// 2: the kinematics became a choice (Kinematics below) and the scenes run small_strain; a
//    green_lagrange run is bit-identical to version 1's.
// 3: the variants meet a uniform displacement patch's edges with calibrated springs
//    (mps/patch_edge.hpp; mps.patch_edge = auto): their results on such scenes moved. The seed, the
//    traction scenes and mps.patch_edge = prescribed are bit-identical to version 2.
inline constexpr int numerics_version = 3;

enum class Rotation { polar, bond, none };

// Which equations the operator discretises (formulation.md §1-2; issue "which problem each method
// solves"):
// small_strain   linear elastodynamics, what every reference of the suite solves: the variational
//                variants take E = sym G and the stress S = C : E in place of P (no geometric
//                term); the seed takes its rotation linearised, theta = the atan2 argument's
//                first order (sin theta = sarg / carg at rest, cos theta - 1 = 0). The operator is
//                then linear in u: the exact linearisation of green_lagrange's at u = 0.
// green_lagrange geometrically exact (large deformation): the variants' Green-Lagrange strain and
//                first Piola-Kirchhoff stress (V2), the seed's rotation by atan2 (S6-S7).
enum class Kinematics { small_strain, green_lagrange };

// The sums of the update over its particles (symplectic_euler below).
struct UpdateSums {
    double v2 = 0.0;
    double ua = 0.0;
};

// (S1): w(r) = re/r - 1 for 0 < r <= re, else 0.
[[nodiscard]] inline double weight(double r, double re) { return (r > 0.0 && r <= re) ? re / r - 1.0 : 0.0; }

// One lattice offset of the stencil with its per-pair constants (the same for every particle of
// the unjittered lattice): r0_ij = (dx, dz), w = w(|r0_ij|), wl = w / |r0_ij|^2.
struct Offset {
    int di = 0;
    int dk = 0;
    double dx = 0.0;
    double dz = 0.0;
    double w = 0.0;
    double wl = 0.0;
    // Variational variants only (drp's long offsets): the pair carries weight only for particles of the
    // interior class (VariationalGeometry::cls = 1); see VariationalParams.
    bool banded = false;
};

// Particles p = k n1 + i (x1 fastest), k the depth row (k = 0 is the top row).
struct Stencil {
    std::int64_t n1 = 0;
    std::int64_t n3 = 0;
    std::vector<Offset> offsets;
};

// CSR neighbour list built once on the initial configuration, with the same per-pair constants.
struct NeighbourList {
    std::vector<std::int64_t> start;  // n + 1
    std::vector<std::int32_t> index;
    std::vector<double> dx, dz, w, wl;
    std::vector<std::uint8_t> banded;  // per entry, the Offset's `banded` (empty: none banded)
};

// The stencil's pairs as a CSR list (every existing offset of every particle, sorted by j, with
// the offsets' constants): the list path of the variational variants, used to check their stencil
// passes against a plain loop over pairs.
[[nodiscard]] NeighbourList stencil_neighbour_list(const Stencil& st);

// Per-particle constants of the initial configuration (the seed).
struct Geometry {
    std::vector<double> n;                       // (S2) initial number density n_i
    std::vector<double> ainv11, ainv13, ainv33;  // A_i^-1, A_i = sum_j w_ij r0_ij (x) r0_ij
    // How the rotation passes turn the atan2 arguments into (cos - 1, sin): small_strain linearised.
    Kinematics kinematics = Kinematics::small_strain;
};

// Per-particle constants of a variational variant: B_i = (sum_j W_ij r0_ij (x) r0_ij)^-1 with the
// variant's pair weight W (the particle's own class), and the class cls_i (1: interior, 0: boundary
// band).
struct VariationalGeometry {
    std::vector<double> binv11, binv13, binv33, cls;
};

// Constants of the step (formulation.md §2, d = 2).
struct Coefficients {
    double div_scale = 0.0;   // d / n0                       (S3)
    double acc_scale = 0.0;   // 2d / (n0 rho)                (S4, S5, S12)
    double q11 = 0.0;         // P1 = q11 e11 + q13 e33,  q11 = C11 - 2 C55
    double q13 = 0.0;         //                          q13 = C13
    double q33 = 0.0;         // P3 = q13 e11 + q33 e33,  q33 = C33 - 2 C55
    double c55x2 = 0.0;       // 2 C55                         (S12 Laplacian term)
    Rotation rotation = Rotation::polar;
};

// Rotation of each particle, stored as (cos theta - 1, sin theta): cos - 1 = -sin^2/(1 + cos)
// keeps the small rotations of a wave (~1e-4) accurate to round-off of the strain.
struct RotationView {
    std::span<double> cm1;
    std::span<double> sn;
};

// Pass 1, (S6-S7) with formulation.md's three options: theta_i from the current displacements.
// polar: F_i = I + [sum_j w du (x) r0] A_i^-1, theta = atan2(F31 - F13, F11 + F33);
// bond:  theta = atan2(sum_j wl r0 x r, sum_j wl r0 . r); none: theta = 0.
// cos and sin are the normalised atan2 arguments (no trigonometry); with g.kinematics = small_strain
// their first order at rest: cos - 1 = 0, sin = sarg / carg0 (carg0 = 2 polar, n_i bond).
// The stencil passes sum each particle's pairs in registers, one vectorised loop per row over the
// particles whose whole stencil exists (mps/src/seed_kernels.cpp, pair terms in pair_terms.hpp).
void rotation_stencil(const Stencil& st, Rotation rot, const Geometry& g, std::span<const double> u1,
                      std::span<const double> u3, RotationView out);
void rotation_list(const NeighbourList& nl, Rotation rot, const Geometry& g, std::span<const double> u1,
                   std::span<const double> u3, RotationView out);

// Pass 2, (S3) with d = 2 and (S12)'s particle "stress": e11 = (d/n0) sum wl u_ij,1 r0_1,
// e33 = (d/n0) sum wl u_ij,3 r0_3; P1 = q11 e11 + q13 e33, P3 = q13 e11 + q33 e33.
void stress_stencil(const Stencil& st, const Coefficients& c, std::span<const double> u1,
                    std::span<const double> u3, std::span<const double> cm1, std::span<const double> sn,
                    std::span<double> p1, std::span<double> p3);
void stress_list(const NeighbourList& nl, const Coefficients& c, std::span<const double> u1,
                 std::span<const double> u3, std::span<const double> cm1, std::span<const double> sn,
                 std::span<double> p1, std::span<double> p3);

// Pass 3, (S12) with (S5) and (S4): rho a_i = (2d/n0) sum wl [1/2 (S_i + S_j) r0_ij]
// + 2 C55 (2d/n0) sum wl u_ij. Both pair terms are antisymmetric in (i, j).
void acceleration_stencil(const Stencil& st, const Coefficients& c, std::span<const double> u1,
                          std::span<const double> u3, std::span<const double> cm1,
                          std::span<const double> sn, std::span<const double> p1,
                          std::span<const double> p3, std::span<double> a1, std::span<double> a3);
void acceleration_list(const NeighbourList& nl, const Coefficients& c, std::span<const double> u1,
                       std::span<const double> u3, std::span<const double> cm1,
                       std::span<const double> sn, std::span<const double> p1,
                       std::span<const double> p3, std::span<double> a1, std::span<double> a3);

// The seed's three passes fused in tiles (kernels.hpp "Fused passes" below): per tile of T rows the
// rotation of T + 4R rows and the stress of T + 2R rows into the thread's buffer
// (seed_tile_doubles), the acceleration of the T rows from them, and with `up` the update.
struct TileScratch;
struct FusedUpdate;
[[nodiscard]] std::size_t seed_tile_doubles(const Stencil& st, std::int64_t rows);
UpdateSums seed_fused_stencil(const Stencil& st, Rotation rot, const Geometry& g, const Coefficients& c,
                              TileScratch& ts, std::span<const double> u1, std::span<const double> u3,
                              std::span<double> a1, std::span<double> a3, const FusedUpdate* up);

// ---------------------------------------------------------------------------------------------
// Variational variants (corrected, drp: an operator whose force is the gradient of one energy, so
// that the linearised operator is symmetric and rigid motions give no force, which the seed's
// rotation removal does not guarantee). One energy, its exact gradient as the force:
//   G_i   = [sum_j W_ij (u_j - u_i) (x) r0_ij] B_i,  B_i = (sum_j W_ij r0_ij (x) r0_ij)^-1   (V1)
//           the weighted least-squares gradient, exact for every linear field at every particle;
//   F_i = I + G_i, E_i = 1/2 (F_i^T F_i - I) (Green-Lagrange), S_i = C : E_i, P_i = F_i S_i   (V2)
//   delta_ij = u_j - u_i - G_i r0_ij   (the fit's residual: zero for linear fields)          (V3)
//   E = sum_i V [ Psi(E_i) + c sum_j W_ij |delta_ij|^2 ], c = kappa / (2 m2), m2 = sum_o W_o dx_o^2 (V4)
// (kappa is the modulus of the stabilisation: its plane-wave symbol is kappa (L(k) - |G(k)|^2), with
// L the stencil Laplacian and G the gradient symbol, both ~ |k|^2, their difference O(k^4 l0^2))
// f = -dE/du. Because G_i is the least-squares fit with the same weights, sum_j W_ij delta_ij (x)
// r0_ij = 0 (the residual is orthogonal to the fit), so the stabilisation's gradient has no
// G-derivative term and the force is a sum of pair terms antisymmetric in (i, j):
//   rho a_k = sum_j [ (W_kj Y_k + W_jk Y_j) r0_kj + 2c (W_kj + W_jk)(u_j - u_k) ],
//   Y = P B - 2c G                                                                             (V5)
// Rigid motions: G = R - I exactly, E = 0, P = 0, Y = -2c (R - I): every pair term cancels.
// W_ij = W_o for ordinary offsets; for `banded` offsets W_ij = W_o cls_i (drp: its negative
// long-offset weight acts only on interior-class particles; the band next to a face uses the
// positive short stencil, so the per-particle stabilisation energy stays positive there).
struct VariationalParams {
    double C11 = 0.0, C13 = 0.0, C33 = 0.0, C55 = 0.0;
    // green_lagrange: (V2) as written; small_strain: E = sym G, P = S = C : E (the energy
    // Psi(sym G): its derivative in G is S, so (V5) stays its exact gradient).
    Kinematics kinematics = Kinematics::small_strain;
    double inv_rho = 0.0;
    double two_c = 0.0;  // 2c = kappa / m2  (V4, V5; lsmps)
    // corrected and drp: 2c per component C along axis A, two_c<C><A> = kappa_CA / m2 (model.hpp
    // AxisModuli; all equal to two_c but for drp's axis moduli). The residual energy is then
    // sum_j W_ij kappa_CA / (2 m2) delta_ij,C^2 with A the axis of the pair: each axis's pairs'
    // residual is still orthogonal to the fit (a stencil without diagonal pairs), so (V5) holds with
    // Y_CA = (P B)_CA - 2c_CA G_CA and the pair term 2c_CA (W_kj + W_jk)(u_j - u_k)_C. A diagonal
    // pair (corrected) needs them equal.
    double two_c11 = 0.0, two_c13 = 0.0, two_c31 = 0.0, two_c33 = 0.0;
};

// Pass 1 of a variational variant: G_i (V1), then Y_i / rho (V2, V5) into y11, y13, y31, y33.
// Both passes sum each particle's pairs in registers, like the seed's (mps/src/variational_kernels.cpp).
void variational_gradient_stencil(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                                  std::span<const double> u1, std::span<const double> u3,
                                  std::span<double> y11, std::span<double> y13, std::span<double> y31,
                                  std::span<double> y33);
// Pass 2: a_k = sum_j [ (W_kj Y_k + W_jk Y_j) r0_kj + 2c (W_kj + W_jk)(u_j - u_k) ] / rho (V5).
void variational_force_stencil(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                               std::span<const double> u1, std::span<const double> u3,
                               std::span<const double> y11, std::span<const double> y13,
                               std::span<const double> y31, std::span<const double> y33,
                               std::span<double> a1, std::span<double> a3);

// ---------------------------------------------------------------------------------------------
// Fused passes (issue #21 "MPS in fewer passes"). The unfused passes above each stream the particle
// arrays through memory; the fused ones work on tiles of T rows [k0, k1) that stay in cache: pass
// 1's intermediate (Y for the variational variants) for the rows [k0 - R, k1 + R) into a small
// per-thread buffer, then the force of the rows [k0, k1) from it and, with a FusedUpdate, the
// symplectic Euler update of those rows while their a is in cache. Each particle's pairs are summed
// by the same code in the same order as in the unfused passes, so a and u are bit-identical to
// theirs. Each thread takes a contiguous block of tiles; the halo rows of pass 1 its previous tile
// computed are moved to the front of its buffer, not computed again (only a thread's first tile
// computes its upper halo).
// Per-thread tile buffers, allocated once (reserve_tiles) and reused every step.
struct TileScratch {
    std::int64_t rows = 0;                   // T
    std::vector<std::vector<double>> thread; // one per OpenMP thread
};
// Buffers for `threads` threads of `doubles` each (the family's *_tile_doubles for T = rows).
void reserve_tiles(TileScratch& ts, std::int64_t rows, std::size_t doubles, int threads);

// The update fused into the force pass: u^{n+1} into un (u^n stays in u: the neighbours of the next
// tiles read it), v in place. Particles within `band` rows or columns of a face are not updated:
// their a goes into a1, a3 for the caller's corrections (face volumes, traction source), and the
// caller updates them afterwards (symplectic_euler_indexed). band >= R + 1 covers the face-volume
// pass's particles and neighbours.
struct FusedUpdate {
    double dt = 0.0;
    std::span<double> v1, v3;
    std::span<double> un1, un3;
    std::int64_t band = 0;
};

// The variational variants' two passes fused in tiles (ts.rows rows; buffers of
// variational_tile_doubles). up == nullptr: a of every particle into a1, a3 (acceleration only);
// else the update as FusedUpdate says, returning its sums over the updated particles. y11..y33
// non-empty (the face lattice): Y / rho of the particles within max(band, R + 1) of a face into them
// (what variational_face_volumes reads); the rest of them is not written.
struct CompositeStencil;  // below: the linear interior as one stencil (small_strain); nullptr: the passes everywhere
[[nodiscard]] std::size_t variational_tile_doubles(const Stencil& st, std::int64_t rows);
UpdateSums variational_fused_stencil(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                                     TileScratch& ts, std::span<const double> u1, std::span<const double> u3,
                                     std::span<double> a1, std::span<double> a3, const FusedUpdate* up,
                                     std::span<double> y11, std::span<double> y13, std::span<double> y31,
                                     std::span<double> y33, const CompositeStencil* composite = nullptr);

// The same two passes on a neighbour list (stencil_neighbour_list of the variant's stencil: the
// entries' `banded` flags and the class array as on the stencil).
void variational_gradient_list(const NeighbourList& nl, const VariationalParams& vp, const VariationalGeometry& g,
                               std::span<const double> u1, std::span<const double> u3, std::span<double> y11,
                               std::span<double> y13, std::span<double> y31, std::span<double> y33);
void variational_force_list(const NeighbourList& nl, const VariationalParams& vp, const VariationalGeometry& g,
                            std::span<const double> u1, std::span<const double> u3, std::span<const double> y11,
                            std::span<const double> y13, std::span<const double> y31, std::span<const double> y33,
                            std::span<double> a1, std::span<double> a3);

// lsmps (least-squares MPS in the manner of Tamai & Koshizuka 2014; mps/src/lsmps_kernels.cpp): the same energy
// (V2, V4) with the fit of order 2. Per particle the weighted least-squares Taylor fit
//   u_j - u_i ~ C_i phi(r0_ij),  phi(r) = (x, z, x^2/2, x z, z^2/2) / (1, 1, l0, l0, l0),
//   C_i = [sum_j W_ij (u_j - u_i) (x) phi_ij] M_i^-1,  M_i = sum_j W_ij phi_ij (x) phi_ij      (L1)
// gives G_i = the first two columns of C_i (exact for every quadratic field at every particle
// with M_i regular, the faces included) and the residual delta_ij = u_j - u_i - C_i phi_ij
// (zero for quadratic fields). With g_ij = W_ij (M_i^-1 phi_ij)_{1,2}, the force is again a sum of
// antisymmetric pair terms; phi(-r) = (-l, q) for phi(r) = (l, q):
//   rho a_k = sum_j W_kj [ (Y_k^l + Y_j^l) l_kj + (Y_k^q - Y_j^q) q_kj + 4c (u_j - u_k) ],
//   Y = P [M^-1]_{rows 1,2} - 2c C  (2 x 5)                                                    (L2)
// M_i^-1 depends only on which stencil offsets exist, i.e. on the particle's distances to the four
// faces clamped at the stencil radius: `type` indexes a small table of them.
struct LsmpsGeometry {
    std::vector<std::int32_t> type;     // per particle
    std::vector<double> minv;           // 25 per type, row-major M^-1
    double l0 = 0.0;
};
void lsmps_fit_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                       std::span<const double> u1, std::span<const double> u3,
                       std::span<double> y);  // y: 10 arrays of n (Y_ab, a = 1, 3; b = 1..5)
void lsmps_force_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                         std::span<const double> u1, std::span<const double> u3, std::span<const double> y,
                         std::span<double> a1, std::span<double> a3);

// lsmps's two passes fused in tiles, as variational_fused_stencil (buffers of lsmps_tile_doubles:
// the ten Y over T + 2R rows). y non-empty (the face lattice): Y of the band into it (10 arrays of
// n, as lsmps_fit_stencil's), what lsmps_face_volumes reads.
[[nodiscard]] std::size_t lsmps_tile_doubles(const Stencil& st, std::int64_t rows);
UpdateSums lsmps_fused_stencil(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                               TileScratch& ts, std::span<const double> u1, std::span<const double> u3,
                               std::span<double> a1, std::span<double> a3, const FusedUpdate* up,
                               std::span<double> y);

// The same two passes on a neighbour list (stencil_neighbour_list of the lattice stencil; the
// particles' M^-1 by `type` as on the stencil).
void lsmps_fit_list(const NeighbourList& nl, const VariationalParams& vp, const LsmpsGeometry& lg,
                    std::span<const double> u1, std::span<const double> u3, std::span<double> y);
void lsmps_force_list(const NeighbourList& nl, const VariationalParams& vp, const LsmpsGeometry& lg,
                      std::span<const double> u1, std::span<const double> u3, std::span<const double> y,
                      std::span<double> a1, std::span<double> a3);

// ---------------------------------------------------------------------------------------------
// The face-aligned lattice (ModelSettings::boundary = face; mps/README.md "Boundary"): particles on
// the faces x1 = 0, W and x3 = 0, H, each carrying the volume of its part of the plate: v_i = 1/2
// on a face, 1/4 at a corner, 1 inside (the trapezoidal rule). The energy (V4) becomes
//   E = sum_i v_i V e_i,   rho v_k a_k = -dE/du_k / V,
// still one energy with a symmetric linearised operator under the mass matrix diag(rho v_i V). The
// passes above compute the force of sum_i e_i (every v = 1); the correction subtracts, for each
// particle with v_i < 1, the share (1 - v_i) of its own energy e_i in the pair terms of its pairs
// (on i and, with the opposite sign, on each neighbour j: the pair terms stay antisymmetric, so
// momentum balance is exact), then divides each such particle's force by v_i. It touches only the
// particles on the faces and their neighbours: the interior passes are unchanged.
struct FaceVolumes {
    std::vector<std::int64_t> index;  // the particles with v < 1, ascending
    std::vector<double> deficit;      // 1 - v_i
    std::vector<double> inv_v;        // 1 / v_i
    // v_p: 1 unless p is listed (a binary search of index).
    [[nodiscard]] double volume(std::int64_t p) const {
        const auto it = std::lower_bound(index.begin(), index.end(), p);
        return (it != index.end() && *it == p) ? 1.0 - deficit[static_cast<std::size_t>(it - index.begin())] : 1.0;
    }
};
// On a variational variant's stencil (corrected, drp), after variational_force_stencil; y the Y / rho
// of pass 1.
void variational_face_volumes(const Stencil& st, const VariationalParams& vp, const VariationalGeometry& g,
                              const FaceVolumes& fv, std::span<const double> u1, std::span<const double> u3,
                              std::span<const double> y11, std::span<const double> y13,
                              std::span<const double> y31, std::span<const double> y33, std::span<double> a1,
                              std::span<double> a3);
// On lsmps's stencil, after lsmps_force_stencil; y its ten Y / rho arrays.
void lsmps_face_volumes(const Stencil& st, const VariationalParams& vp, const LsmpsGeometry& lg,
                        const FaceVolumes& fv, std::span<const double> u1, std::span<const double> u3,
                        std::span<const double> y, std::span<double> a1, std::span<double> a3);

// (S13-S14) symplectic Euler, v <- v + dt a; u <- u + dt v. Returns, for the energy history, the
// sums over particles of v_old . v_new (v^{n-1/2} . v^{n+1/2}: with the strain energy at u^n this is
// the energy the leap-frog conserves exactly for a symmetric linear operator) and of u.a.
UpdateSums symplectic_euler(double dt, std::span<const double> a1, std::span<const double> a3,
                            std::span<double> v1, std::span<double> v3, std::span<double> u1,
                            std::span<double> u3);
// The same update with u^{n+1} written to un (u keeps u^n): on `count` particles from the given
// pointers (the fused passes' tiles), on whole arrays, and on the listed particles (the band the
// fused passes leave to the caller). The same arithmetic per particle as symplectic_euler, so u^{n+1}
// and v^{n+1} are bit-identical to its; the sums differ in the order of summation only.
UpdateSums symplectic_euler_range(double dt, const double* a1, const double* a3, double* v1, double* v3,
                                  const double* u1, const double* u3, double* un1, double* un3, std::int64_t count);
UpdateSums symplectic_euler_to(double dt, std::span<const double> a1, std::span<const double> a3,
                               std::span<double> v1, std::span<double> v3, std::span<const double> u1,
                               std::span<const double> u3, std::span<double> un1, std::span<double> un3);
UpdateSums symplectic_euler_indexed(double dt, std::span<const std::int64_t> index, std::span<const double> a1,
                                    std::span<const double> a3, std::span<double> v1, std::span<double> v3,
                                    std::span<const double> u1, std::span<const double> u3, std::span<double> un1,
                                    std::span<double> un3);

// ---------------------------------------------------------------------------------------------
// The linear interior as one stencil (issue #34). With small_strain kinematics a variational
// variant's operator is linear in u, and on the particles at least 2R from every face (R the
// stencil's reach: every particle within R of them has its whole stencil, the interior class and
// the interior B) it is the same constant stencil everywhere:
//   a_1(p) = sum_d [K11(d) u1(p + d) + K13(d) u3(p + d)],  a_3(p) = sum_d [K31(d) u1 + K33(d) u3],
// |d_i|, |d_k| <= 2R. The fused pass computes a there in one sweep over u (no Y, no second pass);
// the band of 2R next to the faces keeps the two passes. K is measured, not derived: the response
// of the variant's own unfused passes to a unit displacement on a model lattice of (8R + 3)^2
// particles (composite_measure), so it is the operator the passes compute, to round-off. The
// lattice's and the (orthotropic, axis-aligned) material's mirror symmetries make K11, K33 even
// and K13, K31 odd in each component of d; the sweep sums each mirror orbit's displacements first
// and multiplies once (a quarter of the multiplies), the even part in differences from u(p)
// (K(0) = -sum of the others: a uniform translation gives exactly no force, as in the passes).
// Entries below 1e-12 of the largest are the exact zeros of that symmetry (the measurement leaves
// round-off there); an entry that breaks the symmetry, or a K(0) that is not minus the others' sum,
// by more makes composite_measure return no stencil (the passes then run everywhere). The
// composite's a differs from the passes' by round-off only (1e-16 of the largest term here; the
// test tier 1e-14), so its results are not bit-identical to numerics version 3's passes but within
// the regression tier.
struct CompositeStencil {
    static constexpr int kMax = 64;
    int reach = 0;            // 2R: the stencil's reach, and the band the passes keep
    double k11c = 0.0, k33c = 0.0;  // d = 0
    // Mirror pairs on the axes, (a, 0) with (-a, 0) and (0, b) with (0, -b): even part only.
    int na = 0;
    int adi[kMax], adk[kMax];
    double ak11[kMax], ak33[kMax];
    // Off-axis orbits (a, b), a, b > 0, of four points: the even part (K11, K33, zero for an axis
    // stencil like drp's) and the odd part (K13, K31).
    int nq = 0;
    int qdi[kMax], qdk[kMax];
    double qk11[kMax], qk33[kMax], qk13[kMax], qk31[kMax];
    bool even_off_axis = false;  // some off-axis orbit has an even part (corrected; not drp)
    // Separable odd part (drp: the orbits (1|2, 1|2), no even part off the axes): K13(a, b) =
    // s13 f(a) g(b), K31(a, b) = s31 f(a) g(b), f(1) = g(1) = 1, to 1e-12. The sweep then takes it as
    // a difference across rows of the row difference D(q) = sum_a f(a) (u(q + a) - u(q - a)), each
    // row's D computed once (composite_drow) and read by the four rows within 2 of it: 8 loads a
    // particle and component instead of 16.
    bool separable = false;
    double sf[3] = {0.0, 1.0, 0.0}, sg[3] = {0.0, 1.0, 0.0}, s13 = 0.0, s31 = 0.0;
    [[nodiscard]] int points() const { return 1 + 2 * na + 4 * nq; }
};

// K of the linear operator `apply` (a = A u on a model lattice of m x m particles, m = 8R + 3,
// unit displacements at its centre), as above; `ok` false when the symmetry does not hold.
struct CompositeMeasure {
    CompositeStencil cs;
    bool ok = false;
    double asymmetry = 0.0;  // the largest departure from the mirror symmetry, over the largest |K|
};
using CompositeApply = std::function<void(std::span<const double> u1, std::span<const double> u3,
                                          std::span<double> a1, std::span<double> a3)>;
[[nodiscard]] CompositeMeasure composite_measure(int R, const CompositeApply& apply);

// a of the particles [pb, pe) of one row (all at least reach from every face) by the composite
// stencil, into A1, A3 at the particles' indices (whole arrays or tile buffers shifted as the
// fused passes' are); n1 the lattice's row length. With `up` also their update (v in place, u^{n+1}
// into up->un1, un3, as symplectic_euler_range), returning its sums.
//
// A separable stencil's sweep reads the row differences of rows k - 2, k - 1, k + 1, k + 2 (k the
// row of [pb, pe)) from `d` (D of u1 in d1, of u3 in d3, each indexed by the particles of row k:
// d1[q][p] is row k + dq's D at p's column); composite_drow computes a row's D into D1, D3 at its
// particles' indices, on its columns [pb, pe).
struct CompositeRows {
    const double *d1[4], *d3[4];  // rows k - 2, k - 1, k + 1, k + 2
};
UpdateSums composite_row(const CompositeStencil& cs, std::int64_t n1, std::int64_t pb, std::int64_t pe,
                         const double* U1, const double* U3, double* A1, double* A3, const FusedUpdate* up,
                         const CompositeRows* d = nullptr);
void composite_drow(const CompositeStencil& cs, std::int64_t pb, std::int64_t pe, const double* U1, const double* U3,
                    double* D1, double* D3);

}  // namespace wave::mps
