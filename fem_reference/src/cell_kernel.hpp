// The project's own sum-factorised stiffness kernel for GLL-collocated vector Q_p quadrilaterals
// (formulation.md §1, §4), vectorised ACROSS cells: kLanes cells of a batch sit in the SIMD lanes,
// their data in a cell-batched layout ([component][node][lane]). deal.II-free: the tables are
// built from a MatrixFree object in elastic_operator.cpp; here only arrays and arithmetic.
//
// Why our own: Debian's deal.II is built with DEAL_II_VECTORIZATION_WIDTH_IN_BITS = 0, so its
// VectorizedArray<double> has one lane and FEEvaluation runs scalar. This kernel's batch loops are
// `#pragma omp simd` loops over kLanes doubles, compiled for three instruction sets (baseline,
// AVX2 + FMA, AVX-512) and picked at run time by the CPU (target_clones, as mps/ does): the build
// stays portable.
//
// Per cell of size hx x hz (axis-aligned, affine: J = diag(hx, hz)), on the (p+1)^2 Gauss-Lobatto
// points that are also the nodes (collocation), with D[a][k] = l_k'(x_a) on [0, 1]:
//   du/dx1 at (a, b) = (1/hx) sum_k D[a][k] u(k, b),  du/dx3 = (1/hz) sum_k D[b][k] u(a, k);
//   eps11 = du1/dx1, eps33 = du3/dx3, gamma13 = du1/dx3 + du3/dx1;
//   sigma11 = C11 eps11 + C13 eps33, sigma33 = C13 eps11 + C33 eps33, sigma13 = C55 gamma13;
//   (K u)_i = sum_q w_q |J| sigma(q) : eps(phi_i)(q)  (the transposed derivatives).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace wave::fem::kernel {

// Cells per batch: one AVX-512 register of doubles (two AVX2 registers, four SSE2 ones).
inline constexpr int kLanes = 8;

// Plane-strain orthotropic stiffness, x = x1, y = x3 (formulation.md §1).
struct Orthotropic {
    double c11 = 0.0, c13 = 0.0, c33 = 0.0, c55 = 0.0;
};

// The cells of one process in batches of kLanes, in chunks of a few cell rows, the chunks in two
// phases (even and odd chunks): two chunks of one phase share no node, so the threads work on one
// phase's chunks at once, each chunk by one thread, its batches row by row (the rows of a chunk
// share nodes: the nodes a batch adds to are still in cache from the batch before and the row
// below). Inside a batch the cells may share nodes (a strip of neighbours): its scatter is lane
// by lane. The order in which a node's contributions are summed is the batches' order, the same
// on any number of threads.
struct CellBatches {
    int degree = 0;
    int n_nodes = 0;                   // (p+1)^2 per component
    std::vector<std::uint32_t> index;  // [batch][component][node (lexicographic, x1 fastest)][lane]
    std::vector<double> inv_hx;        // [batch][lane] 1 / hx
    std::vector<double> inv_hz;        // [batch][lane] 1 / hz
    std::vector<double> jxw;           // [batch][lane] |J| = hx hz (0 in an empty lane)
    std::vector<std::uint8_t> lanes;   // [batch] the used lanes, from lane 0
    std::vector<std::size_t> chunk_begin;   // chunk k: batches [chunk_begin[k], chunk_begin[k+1])
    std::vector<std::size_t> phase_begin;   // phase q: chunks [phase_begin[q], phase_begin[q+1])
    std::vector<double> derivative;    // [a][k] = l_k'(x_a), (p+1)^2, Gauss-Lobatto x on [0, 1]
    std::vector<double> weight;        // p+1 Gauss-Lobatto weights on [0, 1]

    [[nodiscard]] std::size_t n_batches() const { return lanes.size(); }
};

// The degrees the kernel has compiled instances for.
[[nodiscard]] bool supports_degree(int degree);

// dst += K src over all batches (src: local values including ghosts, as indexed; dst likewise).
// Threads over the chunks of each phase in turn.
void add_stiffness(const CellBatches& cells, const Orthotropic& c, const double* src, double* dst,
                   int threads);

// m += rho * sum_cells w_q |J| at each node, both components: the lumped Gauss-Lobatto mass.
void add_lumped_mass(const CellBatches& cells, double rho, double* m);

}  // namespace wave::fem::kernel
