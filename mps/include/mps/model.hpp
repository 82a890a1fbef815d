// The MPS particle model of formulation.md §2 built once on the initial configuration: particles,
// neighbour structure (stencil or CSR list), per-particle constants, n0, and the acceleration
// operator a(u) that the time loop, the stable-dt power iteration, the tests and the benchmark
// all apply.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mps/kernels.hpp"
#include "wave/material.hpp"

namespace wave::mps {

enum class NeighbourPath { stencil, list };

// The operator: seed = formulation.md §2; corrected and drp are the variational
// operator (V1-V5, kernels.hpp) with the seed's stencil and weights (corrected) or a dispersion-
// optimised axis stencil (drp); lsmps the same with a second-order least-squares fit.
enum class Variant { seed, corrected, lsmps, drp };

// Where the lattice sits (mps/README.md "Boundary"): cell = the seed's, a particle at the centre of
// each l0 x l0 cell (the outer rows and columns l0/2 inside the faces, every volume l0^2); face =
// particles on the faces and corners (n + 1 per side), with volume fractions 1/2 on a face and 1/4
// at a corner (kernels.hpp FaceVolumes), so the source row is the loaded face itself. Variational
// variants only.
enum class Boundary { cell, face };

// drp's stabilisation moduli (mps/README.md "Axis moduli"): isotropic, one kappa for both
// components along both axes (kDrpKappaOverC55 C55); axis, one per component and axis
// (axis_moduli below). Only drp: its stencil has no diagonals, so the residual of each axis's
// pairs stays orthogonal to the fit and the force keeps its pair form (kernels.hpp V5).
enum class Stabilisation { isotropic, axis };

// drp (mps/README.md "Variants"): pair weights W = w/|r0|^2 with w = 1 at |r0| = l0 and
// w = kDrpW2 at |r0| = 2 l0 on the axes (no diagonals), kappa = kDrpKappa C55. Chosen by the
// minimax of the interior phase error per wavelength travelled (mps/tools/drp_design.py).
inline constexpr double kDrpW2 = -0.2496;
inline constexpr double kDrpKappaOverC55 = 1.331;
// corrected and lsmps: kappa = 2 C55, the seed's Laplacian modulus (then the corrected variant's
// interior P branch is the seed's).
inline constexpr double kCorrectedKappaOverC55 = 2.0;

// Rows per tile of the fused passes: the tile's intermediate (Y: 4 arrays over T + 2R rows), its a
// and the u rows it reads stay within a core's L2 / L3 at the scenes' widths (~1000 particles).
inline constexpr std::int64_t kDefaultTileRows = 16;

struct ModelSettings {
    std::int64_t n1 = 0;     // particles along x1
    std::int64_t n3 = 0;     // particles along x3 (depth)
    double l0 = 0.0;         // lattice spacing (m)
    double re_over_l0 = 2.1; // (S1) influence radius re = re_over_l0 l0
    double jitter = 0.0;     // uniform jitter of each coordinate in [-jitter, jitter] l0
    std::uint64_t seed = 1;
    NeighbourPath path = NeighbourPath::stencil;
    bool n0_interior = false;  // false: mean of the initial n_i over all particles (the seed)
    Rotation rotation = Rotation::polar;
    Kinematics kinematics = Kinematics::small_strain;
    Variant variant = Variant::seed;
    Boundary boundary = Boundary::cell;
    double drp_w2 = kDrpW2;                 // drp only (tests vary it)
    double drp_kappa_over_c55 = kDrpKappaOverC55;
    Stabilisation stabilisation = Stabilisation::isotropic;
    // The fused passes (kernels.hpp "Fused passes") where the variant has them, in tiles of
    // tile_rows rows (0: kDefaultTileRows); false: the unfused passes (the benchmark's before, a
    // test oracle).
    bool fused = true;
    std::int64_t tile_rows = 0;
    // The fused passes of a variational variant with small_strain kinematics compute a at the
    // particles 2R or more from every face by the composite stencil (kernels.hpp CompositeStencil);
    // false: the passes everywhere (a test oracle, the benchmark's before).
    bool composite = true;
    Material material;
};

[[nodiscard]] Rotation parse_rotation(const std::string& s);
[[nodiscard]] const char* to_string(Rotation r);
[[nodiscard]] Variant parse_variant(const std::string& s);
[[nodiscard]] const char* to_string(Variant v);
[[nodiscard]] Boundary parse_boundary(const std::string& s);
[[nodiscard]] Kinematics parse_kinematics(const std::string& s);
[[nodiscard]] Stabilisation parse_stabilisation(const std::string& s);
[[nodiscard]] const char* to_string(Stabilisation s);
[[nodiscard]] const char* to_string(Kinematics k);
[[nodiscard]] const char* to_string(Boundary b);

// The lattice's particle positions along a side of `length`: cell (i + 1/2) l0, i < length / l0;
// face i l0, i <= length / l0.
[[nodiscard]] double lattice_position(Boundary b, std::int64_t i, double l0);
[[nodiscard]] std::int64_t lattice_count(Boundary b, std::int64_t cells);

// The volume fractions v_i of the face-aligned lattice (1/2 on a face, 1/4 at a corner): the
// particles with v < 1. Empty for the cell lattice.
[[nodiscard]] FaceVolumes face_volumes(const ModelSettings& s);

// The stencil of a variational variant (corrected: lattice_offsets; drp: the axis stencil with
// its banded long offsets) and its kappa (Pa).
[[nodiscard]] std::vector<Offset> variant_offsets(const ModelSettings& s);
[[nodiscard]] double variant_kappa(const ModelSettings& s);

// The stabilisation moduli per component C along axis A (Pa): the pairs along x_A carry
// kappa_CA on u_C (kernels.hpp V4 with kappa per axis and component). isotropic: all four are
// variant_kappa. axis (drp): kappa_CA = 6/5 Gamma_CC(e_A), the material's modulus of the axis wave
// of that component (C11, C55 along x1; C55, C33 along x3), which cancels the k^6 term of the axis
// symbol (sixth order along the axes; drp's gradient is fourth order at w2 = -1/4), except where
// the checkerboard mode would then be stiffer than the isotropic operator's stiffest mode: there
// kappa_CA stays variant_kappa, so the time step is the isotropic design's.
struct AxisModuli {
    double k11 = 0.0, k13 = 0.0, k31 = 0.0, k33 = 0.0;  // k<C><A>: component C, axis A
};
[[nodiscard]] AxisModuli axis_moduli(const ModelSettings& s);

// The lattice offsets within re (in units of l0) with their (S1) weights: the stencil of an
// interior particle of the unjittered lattice.
[[nodiscard]] std::vector<Offset> lattice_offsets(double l0, double re_over_l0);

// General neighbour list by cell lists (cells of size re) on arbitrary initial positions: every
// j != i with 0 < |r0_ij| <= re, sorted by j.
[[nodiscard]] NeighbourList build_neighbour_list(std::span<const double> x1, std::span<const double> x3,
                                                 double re);

// What the time loop adds to a between the operator's force and the update (Operator::step): the
// traction source, the face lattice's energy bookkeeping. Called once per step with a valid on
// the particles within `band` of a face (all particles when the operator has no fused step).
class StepHook {
public:
    virtual ~StepHook() = default;
    virtual void before_update(std::span<double> a1, std::span<double> a3) = 0;
};

// The interface of every variant's operator: a = acceleration of the displacement field u, on the
// particles of the model that built it. Each variant's type holds its own state only.
class VariantOperator {
public:
    virtual ~VariantOperator() = default;
    virtual void acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                              std::span<double> a3) = 0;
    // One step: a = a(u^n), hook, then (S13-S14) v += dt a, un = u^n + dt v. This default runs the
    // passes and then the update over the arrays; a variant with fused passes overrides it.
    virtual UpdateSums step(double dt, std::span<const double> u1, std::span<const double> u3, std::span<double> v1,
                            std::span<double> v3, std::span<double> un1, std::span<double> un3, std::span<double> a1,
                            std::span<double> a3, StepHook* hook) {
        acceleration(u1, u3, a1, a3);
        if (hook) hook->before_update(a1, a3);
        return symplectic_euler_to(dt, a1, a3, v1, v3, u1, u3, un1, un3);
    }
    // The stencil of the variant's passes (its offsets; on the list path the lattice's).
    [[nodiscard]] virtual const Stencil& stencil() const = 0;
};

// seed (formulation.md §2): passes S6-S7, S3, S12 with S4/S5 on the stencil or the neighbour list.
class SeedOperator final : public VariantOperator {
public:
    // tile_rows > 0 (stencil path): step() runs the fused passes in tiles of that many rows.
    // acceleration() always runs the unfused passes, which keep the intermediate fields below.
    SeedOperator(NeighbourPath path, Rotation rotation, Stencil st, NeighbourList nl, Geometry g, Coefficients c,
                 std::int64_t tile_rows = 0);
    void acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                      std::span<double> a3) override;
    UpdateSums step(double dt, std::span<const double> u1, std::span<const double> u3, std::span<double> v1,
                    std::span<double> v3, std::span<double> un1, std::span<double> un3, std::span<double> a1,
                    std::span<double> a3, StepHook* hook) override;
    [[nodiscard]] const Stencil& stencil() const override { return st_; }
    [[nodiscard]] const NeighbourList& list() const { return nl_; }
    [[nodiscard]] const Geometry& geometry() const { return g_; }
    [[nodiscard]] const Coefficients& coefficients() const { return c_; }
    // The intermediate fields of the last acceleration() call (for tests).
    [[nodiscard]] std::span<const double> cm1() const { return cm1_; }
    [[nodiscard]] std::span<const double> sn() const { return sn_; }
    [[nodiscard]] std::span<const double> p1() const { return p1_; }
    [[nodiscard]] std::span<const double> p3() const { return p3_; }

private:
    NeighbourPath path_;
    Rotation rotation_;
    Stencil st_;
    NeighbourList nl_;
    Geometry g_;
    Coefficients c_;
    std::vector<double> cm1_, sn_, p1_, p3_;
    TileScratch tiles_;               // fused step: per-thread tile buffers (rows 0: unfused)
    std::int64_t band_width_ = 0;     // fused step: R + 1
    std::vector<std::int64_t> band_;  // fused step: the particles within band_width_ of a face
};

// corrected and drp (V1-V5): gradient and force passes on the variant's stencil.
class VariationalOperator final : public VariantOperator {
public:
    // tile_rows > 0: the fused passes (kernels.hpp) in tiles of that many rows; 0: the unfused.
    // composite: the interior's composite stencil (used by the fused passes; none: the passes everywhere).
    VariationalOperator(Stencil st, VariationalGeometry g, const VariationalParams& vp, FaceVolumes fv = {},
                        std::int64_t tile_rows = 0, std::optional<CompositeStencil> composite = std::nullopt);
    void acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                      std::span<double> a3) override;
    UpdateSums step(double dt, std::span<const double> u1, std::span<const double> u3, std::span<double> v1,
                    std::span<double> v3, std::span<double> un1, std::span<double> un3, std::span<double> a1,
                    std::span<double> a3, StepHook* hook) override;
    [[nodiscard]] const Stencil& stencil() const override { return st_; }
    [[nodiscard]] const VariationalGeometry& geometry() const { return g_; }
    [[nodiscard]] const VariationalParams& params() const { return vp_; }
    [[nodiscard]] const std::optional<CompositeStencil>& composite() const { return composite_; }

private:
    Stencil st_;
    VariationalGeometry g_;
    VariationalParams vp_;
    FaceVolumes fv_;
    std::optional<CompositeStencil> composite_;
    std::vector<double> y11_, y13_, y31_, y33_;  // Y / rho (V5); fused: on the band only
    TileScratch tiles_;                          // fused: per-thread tile buffers (rows 0: unfused)
    std::int64_t band_width_ = 0;                // fused: R + 1
    std::vector<std::int64_t> band_;             // fused: the particles within band_width_ of a face
};

// lsmps (L1-L2): fit and force passes on the lattice stencil.
class LsmpsOperator final : public VariantOperator {
public:
    // tile_rows > 0: the fused passes (kernels.hpp) in tiles of that many rows; 0: the unfused.
    LsmpsOperator(Stencil st, LsmpsGeometry lg, const VariationalParams& vp, FaceVolumes fv = {},
                  std::int64_t tile_rows = 0);
    void acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                      std::span<double> a3) override;
    UpdateSums step(double dt, std::span<const double> u1, std::span<const double> u3, std::span<double> v1,
                    std::span<double> v3, std::span<double> un1, std::span<double> un3, std::span<double> a1,
                    std::span<double> a3, StepHook* hook) override;
    [[nodiscard]] const Stencil& stencil() const override { return st_; }
    [[nodiscard]] const LsmpsGeometry& geometry() const { return lg_; }
    [[nodiscard]] const VariationalParams& params() const { return vp_; }

private:
    Stencil st_;
    LsmpsGeometry lg_;  // M^-1 per neighbourhood type (L1)
    VariationalParams vp_;
    FaceVolumes fv_;
    std::vector<double> y_;  // Y (10 n); fused: on the band only
    TileScratch tiles_;               // fused: per-thread tile buffers (rows 0: unfused)
    std::int64_t band_width_ = 0;     // fused: R + 1
    std::vector<std::int64_t> band_;  // fused: the particles within band_width_ of a face
};

// The model: particles, n0 and the variant's operator (built by the constructor from s.variant).
// The variant-specific accessors below throw std::logic_error for another variant.
class Operator {
public:
    explicit Operator(const ModelSettings& s);

    // a = acceleration of the displacement field u (the variant's passes).
    void acceleration(std::span<const double> u1, std::span<const double> u3, std::span<double> a1,
                      std::span<double> a3) {
        op_->acceleration(u1, u3, a1, a3);
    }
    // One time step (VariantOperator::step): u^n in u, u^{n+1} into un, v in place; a holds a(u^n)
    // where the hook saw it valid.
    UpdateSums step(double dt, std::span<const double> u1, std::span<const double> u3, std::span<double> v1,
                    std::span<double> v3, std::span<double> un1, std::span<double> un3, std::span<double> a1,
                    std::span<double> a3, StepHook* hook = nullptr) {
        return op_->step(dt, u1, u3, v1, v3, un1, un3, a1, a3, hook);
    }

    [[nodiscard]] const ModelSettings& settings() const { return s_; }
    [[nodiscard]] std::int64_t size() const { return s_.n1 * s_.n3; }
    [[nodiscard]] std::span<const double> x1() const { return x1_; }  // initial positions
    [[nodiscard]] std::span<const double> x3() const { return x3_; }
    // Volume fractions v_i < 1 (face lattice; empty for the cell lattice): the mass of particle i
    // is rho v_i l0^2.
    [[nodiscard]] const FaceVolumes& volumes() const { return fv_; }
    [[nodiscard]] double n0() const { return n0_; }
    [[nodiscard]] double n0_interior_value() const { return n0_interior_; }
    [[nodiscard]] double n0_mean_value() const { return n0_mean_; }
    [[nodiscard]] bool is_variational() const { return s_.variant != Variant::seed; }
    [[nodiscard]] const VariantOperator& variant_operator() const { return *op_; }
    [[nodiscard]] const Stencil& stencil() const { return op_->stencil(); }
    [[nodiscard]] std::int64_t n_pairs() const;

    [[nodiscard]] const SeedOperator& seed() const;                // seed
    [[nodiscard]] const Coefficients& coefficients() const { return seed().coefficients(); }
    [[nodiscard]] const Geometry& geometry() const { return seed().geometry(); }
    [[nodiscard]] const NeighbourList& list() const { return seed().list(); }
    [[nodiscard]] std::span<const double> cm1() const { return seed().cm1(); }
    [[nodiscard]] std::span<const double> sn() const { return seed().sn(); }
    [[nodiscard]] std::span<const double> p1() const { return seed().p1(); }
    [[nodiscard]] std::span<const double> p3() const { return seed().p3(); }
    [[nodiscard]] const VariationalParams& variational() const;              // corrected, drp, lsmps
    [[nodiscard]] const VariationalGeometry& variational_geometry() const;   // corrected, drp
    // The interior's composite stencil the fused passes use (kernels.hpp CompositeStencil); nullptr:
    // none (the seed, lsmps, green_lagrange, the unfused passes, ModelSettings::composite = false).
    [[nodiscard]] const CompositeStencil* variational_composite() const;
    [[nodiscard]] const LsmpsGeometry& lsmps_geometry() const;               // lsmps

private:
    ModelSettings s_;
    std::vector<double> x1_, x3_;
    FaceVolumes fv_;
    double n0_ = 0.0, n0_interior_ = 0.0, n0_mean_ = 0.0;
    std::unique_ptr<VariantOperator> op_;
};

// Bytes the model needs per particle (for the memory estimate before setup).
[[nodiscard]] double bytes_per_particle(const ModelSettings& s);

// Interpolation of particle fields to fixed points, a CSR of (particle, weight): bilinear on the
// unjittered lattice, weighted least squares (linear fit) in general.
struct Interpolator {
    std::vector<std::int64_t> start;
    std::vector<std::int64_t> index;
    std::vector<double> weight;

    [[nodiscard]] std::size_t points() const { return start.empty() ? 0 : start.size() - 1; }
    [[nodiscard]] double apply(std::size_t k, std::span<const double> field) const {
        double s = 0.0;
        for (std::int64_t e = start[k]; e < start[k + 1]; ++e) s += weight[e] * field[index[e]];
        return s;
    }
};

[[nodiscard]] Interpolator make_interpolator(const Operator& op, std::span<const double> px1,
                                             std::span<const double> px3);

}  // namespace wave::mps
