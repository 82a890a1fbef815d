// The EFIT update kernels (formulation.md §3): staggered-grid velocity-stress finite integration
// (Fellinger et al., Wave Motion 21, 1995) for the orthotropic equations of formulation.md §1.
//
// Grid of n1 x n3 square cells of side h over [0, W] x [0, H] (x3 is depth, x3 = 0 the top face):
//   T11, T33  at cell centres ((i + 1/2) h, (k + 1/2) h)   [n3][n1]
//   T13       at cell corners (i h, k h)                   [n3 + 1][n1 + 1]
//   v1        on vertical faces (i h, (k + 1/2) h)         [n3][n1 + 1]
//   v3        on horizontal faces ((i + 1/2) h, k h)       [n3 + 1][n1]
// all row-major with x1 fastest. The four faces of the body are cell faces, so the stress-free
// condition is exact there: T13 on the boundary corners is identically zero (never updated; the
// harmonic mean of C55 with a vacuum cell is zero), and a boundary velocity node integrates the
// momentum balance over its half cell with zero normal stress outside (the vacuum / image rule).
//
// Kernels are functions over spans: no state, no I/O, no allocation; OpenMP over rows.
#pragma once

#include <cstdint>
#include <span>

namespace efit {

// The numerics version of these kernels: raise it with any change that moves results beyond
// the regression tier (what it decides: wave::SolverDescription::numerics_version).
// 2: the stable dt from the closed-form limit of the homogeneous grid instead of the power
// iteration (efit/solver.hpp), 1e-4 smaller; kernels unchanged. A version-1 run whose dt is the
// same under version 2 is a version-2 run bit for bit (the stored references that are so were
// relabelled, each level's provenance says so; see verification/references/README.md).
inline constexpr int numerics_version = 2;

struct Layout {
    std::int64_t n1 = 0;  // cells along x1
    std::int64_t n3 = 0;  // cells along x3
    // The grid's x1 = 0 face is a mirror plane instead of a free face: the grid is the half
    // x1 >= W/2 of a body symmetric about x1 = W/2, where u1 is odd and u3 even. On the plane
    // v1 = 0 and T13 = 0 (the v1 nodes there are never updated), so each node of the half is
    // updated exactly as in the whole body.
    bool mirror_x0 = false;
    [[nodiscard]] std::int64_t normal_size() const { return n1 * n3; }
    [[nodiscard]] std::int64_t shear_size() const { return (n1 + 1) * (n3 + 1); }
    [[nodiscard]] std::int64_t v1_size() const { return (n1 + 1) * n3; }
    [[nodiscard]] std::int64_t v3_size() const { return n1 * (n3 + 1); }
};

struct Stiffness {
    double C11 = 0.0, C13 = 0.0, C33 = 0.0, C55 = 0.0;
};

// What the top face x3 = 0 does on the source patch, for the top-row v3 nodes
// [begin, begin + size): either an applied normal stress (traction source: sigma33 = -p), or
// prescribed velocities (the hard displacement source), or neither (both spans empty).
struct TopBoundary {
    std::int64_t begin = 0;
    std::span<const double> sigma33;  // applied T33 at x3 = 0 (Pa)
    std::span<const double> hard_v3;  // v3 overwritten with these (m/s)
};

// Sums over the velocity nodes, with weight 1/2 on the half-cell boundary nodes; multiply by
// rho h^2 / 2 for an energy per unit thickness.
struct VelocitySums {
    double old_dot_new = 0.0;  // sum w v^{n-1/2} . v^{n+1/2}: the leap-frog's conserved kinetic form
    double new_sq = 0.0;       // sum w |v^{n+1/2}|^2: a positive norm for the blow-up monitor
};

// Stress half of the leap-frog, T^{n+1} = T^n + dt C : grad v^{n+1/2} (Hooke's law of §1 in rate
// form, centred differences on the staggered grid):
//   T11 += dt/h [C11 (v1(i+1,k) - v1(i,k)) + C13 (v3(i,k+1) - v3(i,k))]
//   T33 += dt/h [C13 (v1(i+1,k) - v1(i,k)) + C33 (v3(i,k+1) - v3(i,k))]
//   T13 += dt/h C55 [(v1(i,k) - v1(i,k-1)) + (v3(i,k) - v3(i-1,k))]   (interior corners only)
// With want_energy, returns sum over cells and corners of T : C^-1 : T of the updated stresses
// (multiply by h^2 / 2 for the strain energy per unit thickness); otherwise 0.
double update_stress(const Layout& g, const Stiffness& c, double dt_over_h,
                     std::span<const double> v1, std::span<const double> v3, std::span<double> t11,
                     std::span<double> t33, std::span<double> t13, bool want_energy);

// Velocity half, rho (v^{n+1/2} - v^{n-1/2}) = dt div T^n (the momentum balance of §1):
//   v1 += dt/(rho h) [(T11(i,k) - T11(i-1,k)) + (T13(i,k+1) - T13(i,k))]
//   v3 += dt/(rho h) [(T13(i+1,k) - T13(i,k)) + (T33(i,k) - T33(i,k-1))]
// On a face the node's control volume is half a cell: the missing normal stress outside is zero
// (or the applied sigma33 on the patch) and the increment is doubled; on a mirror plane
// (Layout::mirror_x0) v1 stays zero. Hard-source nodes are then overwritten. With want_sums, returns the VelocitySums of the update; otherwise zeros.
VelocitySums update_velocity(const Layout& g, double dt_over_rho_h, std::span<const double> t11,
                             std::span<const double> t33, std::span<const double> t13,
                             const TopBoundary& top, std::span<double> v1, std::span<double> v3,
                             bool want_sums);

struct StepSums {
    VelocitySums velocity;  // of the velocity update (when requested)
    double strain = 0.0;    // sum T : C^-1 : T of the updated stresses (when requested)
};

// The scratch a step needs when it computes sums: one value per row and sum (velocity dot and
// square by velocity row, normal and shear strain by stress row).
[[nodiscard]] inline std::int64_t row_sums_size(const Layout& g) { return 4 * (g.n3 + 1); }

// One whole leap-frog step, update_velocity then update_stress, fused into one sweep over the
// rows (stress row k - 1 right after velocity row k) so that each field is streamed from memory
// once per step instead of twice for the stresses and velocities read by the other half.
// The fields are bitwise those of the two calls in sequence; the sums (want_sums: the velocity
// sums, want_energy: the strain sum) are added up row by row in row order, whatever the thread
// count, in `row_sums` (at least row_sums_size(g) values when either is wanted).
StepSums leapfrog_step(const Layout& g, const Stiffness& c, double dt_over_h, double dt_over_rho_h,
                       const TopBoundary& top, std::span<double> t11, std::span<double> t33,
                       std::span<double> t13, std::span<double> v1, std::span<double> v3,
                       bool want_sums, bool want_energy, std::span<double> row_sums = {});

// One step of a block (leapfrog_block): its top boundary and the sums it computes.
struct BlockStep {
    TopBoundary top;
    bool want_sums = false;
    bool want_energy = false;
};

// Called by leapfrog_block right after it updated velocity row k (v1 row k if k < n3, v3 row k)
// in the block's step `step`, on the thread that did it: the row is then at that step's new level
// and stays so until the call returns. The calls for one row come in step order. It may read the
// fields and write its own data (a receiver's running integral, a row of a displacement field),
// nothing the kernels read.
struct RowHook {
    void (*fn)(void* ctx, std::int64_t step, std::int64_t k) = nullptr;
    void* ctx = nullptr;
};

inline constexpr std::int64_t max_block_steps = 64;

// Temporal blocking: steps.size() (<= max_block_steps) leap-frog steps in one call, the fields
// streamed from memory about once for all of them. With two or more threads the rows are split
// at `split` (1 <= split <= n3 - 2; otherwise one thread does everything) into an upper and a
// lower region, each swept by one thread over all the steps as a wave front moving away from the
// split. Each step is leapfrog_step's bit for bit: fields and sums (into sums[i], with
// row_sums_size(g) scratch values per step in row_sums). A velocity row's hook calls of rows
// < split and >= split come from different threads.
void leapfrog_block(const Layout& g, const Stiffness& c, double dt_over_h, double dt_over_rho_h,
                    std::span<const BlockStep> steps, std::span<double> t11, std::span<double> t33,
                    std::span<double> t13, std::span<double> v1, std::span<double> v3, RowHook hook,
                    std::span<double> row_sums, std::span<StepSums> sums, std::int64_t split);

// u += dt v over a whole field (displacement as the time integral of velocity).
void accumulate(double dt, std::span<const double> v, std::span<double> u);
// The same over the values [begin, begin + count) of the fields, on the calling thread.
void accumulate_rows(double dt, std::span<const double> v, std::span<double> u, std::int64_t begin,
                     std::int64_t count);

}  // namespace efit
