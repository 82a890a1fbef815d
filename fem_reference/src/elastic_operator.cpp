// Matrix-free kernels of the stiffness and the lumped mass: deal.II's (step-48 pattern:
// FEEvaluation on the Gauss-Lobatto points of each cell, sum factorisation, no matrix stored) and
// the project's own cell-batched kernel (cell_kernel.hpp), whose tables are built here from the
// same MatrixFree object: deal.II keeps the mesh, the DoFs, the partition and the ghost exchange.
#include "elastic_operator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <deal.II/base/polynomial.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/fe/fe.h>
#include <deal.II/matrix_free/fe_evaluation.h>

#include "cell_kernel.hpp"

namespace wave::fem {

using dealii::VectorizedArray;

dealii::SymmetricTensor<4, 2> orthotropic_stiffness(double c11, double c13, double c33,
                                                    double c55) {
    dealii::SymmetricTensor<4, 2> c;
    c[0][0][0][0] = c11;
    // SymmetricTensor stores only the minor symmetries (ij)(kl); the major symmetry
    // C0011 = C1100, which makes K symmetric, is set by hand.
    c[0][0][1][1] = c13;
    c[1][1][0][0] = c13;
    c[1][1][1][1] = c33;
    c[0][1][0][1] = c55;  // and C0110 = C1001 = C1010: sigma01 = 2 C55 eps01
    return c;
}

namespace {

template <int p>
class MatrixFreeElasticOperator final : public ElasticOperator {
public:
    // n_q_points_1d = p + 1 Gauss-Lobatto points: the quadrature that makes the mass diagonal.
    using Evaluation = dealii::FEEvaluation<2, p, p + 1, 2, double>;

    MatrixFreeElasticOperator(const dealii::MatrixFree<2, double>& data,
                              const dealii::SymmetricTensor<4, 2>& c)
        : data_(data) {
        for (unsigned i = 0; i < 2; ++i)
            for (unsigned j = 0; j < 2; ++j)
                for (unsigned k = 0; k < 2; ++k)
                    for (unsigned l = 0; l < 2; ++l) c_[i][j][k][l] = c[i][j][k][l];
    }

    void vmult(Vector& dst, const Vector& src) const override {
        data_.cell_loop(&MatrixFreeElasticOperator::apply_cells, this, dst, src, true);
    }

    void lumped_mass(Vector& m, double rho) const override {
        Vector dummy;
        data_.initialize_dof_vector(dummy);
        const auto cells = [rho](const dealii::MatrixFree<2, double>& data, Vector& dst,
                                 const Vector&, const std::pair<unsigned, unsigned>& range) {
            Evaluation phi(data);
            dealii::Tensor<1, 2, VectorizedArray<double>> one;
            one[0] = rho;
            one[1] = rho;
            for (unsigned cell = range.first; cell < range.second; ++cell) {
                phi.reinit(cell);
                for (unsigned q = 0; q < phi.n_q_points; ++q) phi.submit_value(one, q);
                phi.integrate(dealii::EvaluationFlags::values);
                phi.distribute_local_to_global(dst);
            }
        };
        data_.template cell_loop<Vector, Vector>(cells, m, dummy, true);
    }

private:
    // sigma = C : eps(u) at each quadrature point, then int sigma : eps(v) (formulation.md §1).
    void apply_cells(const dealii::MatrixFree<2, double>& data, Vector& dst, const Vector& src,
                     const std::pair<unsigned, unsigned>& range) const {
        Evaluation phi(data);
        for (unsigned cell = range.first; cell < range.second; ++cell) {
            phi.reinit(cell);
            phi.gather_evaluate(src, dealii::EvaluationFlags::gradients);
            for (unsigned q = 0; q < phi.n_q_points; ++q)
                phi.submit_symmetric_gradient(c_ * phi.get_symmetric_gradient(q), q);
            phi.integrate_scatter(dealii::EvaluationFlags::gradients, dst);
        }
    }

    const dealii::MatrixFree<2, double>& data_;
    dealii::SymmetricTensor<4, 2, VectorizedArray<double>> c_;
};

// The cell-batched kernel (cell_kernel.hpp) behind the same interface.
class CellBatchedElasticOperator final : public ElasticOperator {
public:
    CellBatchedElasticOperator(kernel::CellBatches cells, const kernel::Orthotropic& c,
                               std::shared_ptr<const dealii::Utilities::MPI::Partitioner> partitioner,
                               int threads)
        : cells_(std::move(cells)), c_(c), partitioner_(std::move(partitioner)), threads_(threads) {}

    void vmult(Vector& dst, const Vector& src) const override {
        dst = 0.0;  // owned and ghost entries
        vmult_into_zero(dst, src);
    }

    void vmult_into_zero(Vector& dst, const Vector& src) const override {
        check(src, "src");
        check(dst, "dst");
        // As MatrixFree::cell_loop: ghosts of src read (exchanged here if not set, and zeroed
        // again after), dst's ghost contributions sent to their owners (which zeroes them again).
        const bool ghosted = src.has_ghost_elements();
        if (!ghosted) src.update_ghost_values();
        kernel::add_stiffness(cells_, c_, src.begin(), dst.begin(), threads_);
        dst.compress(dealii::VectorOperation::add);
        if (!ghosted) src.zero_out_ghost_values();
    }

    void lumped_mass(Vector& m, double rho) const override {
        check(m, "m");
        m = 0.0;
        kernel::add_lumped_mass(cells_, rho, m.begin());
        m.compress(dealii::VectorOperation::add);
    }

private:
    // The tables hold local indices of the MatrixFree partitioner: a vector on another layout
    // would be read wrongly, so it is refused.
    void check(const Vector& v, const char* name) const {
        if (v.get_partitioner().get() != partitioner_.get() && !partitioner_->is_compatible(*v.get_partitioner()))
            throw std::invalid_argument(std::string("cell-batched elastic operator: ") + name +
                                        " is not laid out by the MatrixFree partitioner");
    }

    kernel::CellBatches cells_;
    kernel::Orthotropic c_;
    std::shared_ptr<const dealii::Utilities::MPI::Partitioner> partitioner_;
    int threads_;
};

// |a - b| within round-off of the scale s.
bool close(double a, double b, double s) { return std::abs(a - b) <= 1e-10 * s; }

}  // namespace

std::unique_ptr<ElasticOperator> make_cell_batched_operator(int degree,
                                                            const dealii::MatrixFree<2, double>& data,
                                                            const dealii::SymmetricTensor<4, 2>& c,
                                                            int threads, std::string& why_not) {
    constexpr int W = kernel::kLanes;
    if (!kernel::supports_degree(degree)) {
        why_not = "degree " + std::to_string(degree) + " has no compiled instance";
        return nullptr;
    }
    // Orthotropic in the axes only: C0001 = C1101 = 0 (the kernel has no such terms).
    if (c[0][0][0][1] != 0.0 || c[1][1][0][1] != 0.0) {
        why_not = "the stiffness is not orthotropic in the mesh axes";
        return nullptr;
    }
    const kernel::Orthotropic oc{c[0][0][0][0], c[0][0][1][1], c[1][1][1][1], c[0][1][0][1]};
    if (c[1][1][0][0] != oc.c13) {
        why_not = "the stiffness lacks the major symmetry C0011 = C1100";
        return nullptr;
    }
    const auto& dof_handler = data.get_dof_handler();
    const dealii::FiniteElement<2>& fe = dof_handler.get_fe();
    const int n = degree + 1, N = n * n;
    if (fe.n_components() != 2 || fe.n_base_elements() != 1 || fe.element_multiplicity(0) != 2 ||
        static_cast<int>(fe.base_element(0).dofs_per_cell) != N ||
        static_cast<int>(fe.base_element(0).degree) != degree) {
        why_not = "the element is not FESystem(FE_Q(" + std::to_string(degree) + "), 2)";
        return nullptr;
    }

    // The 1-D Gauss-Lobatto points on [0, 1] (the MatrixFree quadrature and the nodes), their
    // weights, and the derivative matrix D[a][k] = l_k'(x_a) of the Lagrange basis on them.
    const dealii::QGaussLobatto<1> gll(static_cast<unsigned>(n));
    kernel::CellBatches cb;
    cb.degree = degree;
    cb.n_nodes = N;
    const auto basis = dealii::Polynomials::generate_complete_Lagrange_basis(gll.get_points());
    cb.derivative.resize(static_cast<std::size_t>(N));
    cb.weight.resize(static_cast<std::size_t>(n));
    std::vector<double> vd(2);
    for (int a = 0; a < n; ++a) {
        cb.weight[a] = gll.weight(static_cast<unsigned>(a));
        for (int k = 0; k < n; ++k) {
            basis[static_cast<std::size_t>(k)].value(gll.point(static_cast<unsigned>(a))[0], vd);
            cb.derivative[static_cast<std::size_t>(a * n + k)] = vd[1];
        }
    }
    // Each scalar shape function's lexicographic node (x1 index fastest), from its support point.
    const auto& unit = fe.base_element(0).get_unit_support_points();
    const auto position = [&](double x) {
        for (int i = 0; i < n; ++i)
            if (close(x, gll.point(static_cast<unsigned>(i))[0], 1.0)) return i;
        return -1;
    };
    std::vector<int> lex(static_cast<std::size_t>(N));
    for (int j = 0; j < N; ++j) {
        const int i1 = position(unit[static_cast<std::size_t>(j)][0]);
        const int i3 = position(unit[static_cast<std::size_t>(j)][1]);
        if (i1 < 0 || i3 < 0) {
            why_not = "the nodes are not the Gauss-Lobatto points";
            return nullptr;
        }
        lex[static_cast<std::size_t>(j)] = i3 * n + i1;
    }

    // The locally owned cells, their size and their position on the mesh. Every cell must be an
    // axis-aligned rectangle, J = diag(hx, hz): of one size (a uniform mesh), or of a tensor-product
    // mesh whose columns and rows have their own widths (fem_solver --edge-layers).
    struct Cell {
        long i1, i3;
        double hx, hz;
        dealii::DoFHandler<2>::active_cell_iterator it;
    };
    std::vector<Cell> cells;
    double hx = 0.0, hz = 0.0, x_min = std::numeric_limits<double>::max(), z_min = x_min;
    bool uniform = true;
    std::vector<double> xs, zs;  // the owned cells' lower faces in x1 and in x3
    for (const auto& cell : dof_handler.active_cell_iterators()) {
        if (!cell->is_locally_owned()) continue;
        const dealii::Point<2> v0 = cell->vertex(0), v1 = cell->vertex(1), v2 = cell->vertex(2),
                               v3 = cell->vertex(3);
        const double cx = v1[0] - v0[0], cz = v2[1] - v0[1];
        if (hx == 0.0) hx = cx, hz = cz;
        const double s = std::max(std::abs(cx), std::abs(cz));
        if (!(cx > 0.0 && cz > 0.0) || !close(v1[1], v0[1], s) || !close(v2[0], v0[0], s) ||
            !close(v3[0], v1[0], s) || !close(v3[1], v2[1], s)) {
            why_not = "the mesh is not of axis-aligned rectangles";
            return nullptr;
        }
        const double su = std::max(std::abs(hx), std::abs(hz));
        uniform = uniform && close(cx, hx, su) && close(cz, hz, su);
        x_min = std::min(x_min, v0[0]);
        z_min = std::min(z_min, v0[1]);
        xs.push_back(v0[0]);
        zs.push_back(v0[1]);
        cells.push_back({0, 0, cx, cz, cell});
    }
    // Positions: on a uniform mesh by division; on a tensor-product mesh the rank of the cell's
    // lower face among the owned cells' (a row or column no owned cell has is skipped, which keeps
    // two chunks of one phase apart: their cells are at least as far apart on the mesh).
    const auto faces = [](std::vector<double>& v) {
        std::sort(v.begin(), v.end());
        const double scale = v.empty() ? 1.0 : std::max(std::abs(v.front()), std::abs(v.back()));
        v.erase(std::unique(v.begin(), v.end(), [&](double a, double b) { return close(a, b, scale); }), v.end());
    };
    faces(xs);
    faces(zs);
    const auto rank_of = [](const std::vector<double>& v, double x) {
        const auto it = std::lower_bound(v.begin(), v.end(), x - 1e-9 * (std::abs(x) + 1e-30));
        return static_cast<long>(it - v.begin());
    };
    for (Cell& c_ : cells) {
        if (uniform) {
            c_.i1 = std::lround((c_.it->vertex(0)[0] - x_min) / hx);
            c_.i3 = std::lround((c_.it->vertex(0)[1] - z_min) / hz);
            c_.hx = hx, c_.hz = hz;
        } else {
            c_.i1 = rank_of(xs, c_.it->vertex(0)[0]);
            c_.i3 = rank_of(zs, c_.it->vertex(0)[1]);
        }
    }
    // Batches: strips of up to W neighbours along x1 in one row (aligned at multiples of W), row
    // by row. Chunks: R rows (i3 / R), R from the rows alone (so the batch order, hence every
    // node's summation order, is the same on any number of threads): at most 8 rows, at least 32
    // chunks where the rows allow. Phases: even and odd chunks; two chunks of one phase are R >= 1
    // rows apart, so they share no node.
    std::sort(cells.begin(), cells.end(),
              [](const Cell& a, const Cell& b) { return a.i3 != b.i3 ? a.i3 < b.i3 : a.i1 < b.i1; });
    const long rows = cells.empty() ? 0 : cells.back().i3 + 1;
    const long R = std::clamp(rows / 32, 1L, 8L);
    struct Batch {
        long chunk;
        std::size_t first, count;
    };
    std::vector<Batch> batches;
    for (std::size_t k = 0; k < cells.size();) {
        std::size_t e = k + 1;
        while (e < cells.size() && e - k < static_cast<std::size_t>(W) && cells[e].i3 == cells[k].i3 &&
               cells[e].i1 / W == cells[k].i1 / W)
            ++e;
        batches.push_back({cells[k].i3 / R, k, e - k});
        k = e;
    }
    // Even chunks first, then odd ones, each chunk's batches in row order.
    std::stable_sort(batches.begin(), batches.end(), [](const Batch& a, const Batch& b) {
        return (a.chunk & 1) != (b.chunk & 1) ? (a.chunk & 1) < (b.chunk & 1) : a.chunk < b.chunk;
    });
    std::size_t even_chunks = 0;
    for (std::size_t b = 0; b < batches.size(); ++b) {
        if (b == 0 || batches[b].chunk != batches[b - 1].chunk) {
            cb.chunk_begin.push_back(b);
            even_chunks += (batches[b].chunk & 1) == 0;
        }
    }
    cb.phase_begin = {0, even_chunks, cb.chunk_begin.size()};
    cb.chunk_begin.push_back(batches.size());

    const auto& partitioner = data.get_vector_partitioner();
    if (partitioner->locally_owned_size() + partitioner->n_ghost_indices() >
        std::numeric_limits<std::uint32_t>::max()) {
        why_not = "more local DoFs than 32-bit indices hold";
        return nullptr;
    }
    const std::size_t nb = batches.size();
    cb.index.assign(nb * 2 * N * W, 0);
    cb.inv_hx.assign(nb * W, 1.0 / hx);
    cb.inv_hz.assign(nb * W, 1.0 / hz);  // an empty lane: the last cell's, with zero weight
    cb.jxw.assign(nb * W, 0.0);
    cb.lanes.assign(nb, 0);
    std::vector<dealii::types::global_dof_index> dofs(fe.dofs_per_cell);
    for (std::size_t b = 0; b < nb; ++b) {
        const Batch& bt = batches[b];
        cb.lanes[b] = static_cast<std::uint8_t>(bt.count);
        for (int l = 0; l < W; ++l) {
            // An empty lane repeats the last cell's indices with zero weight (read, never written).
            const Cell& cell = cells[bt.first + std::min<std::size_t>(static_cast<std::size_t>(l), bt.count - 1)];
            cb.inv_hx[b * W + l] = 1.0 / cell.hx;
            cb.inv_hz[b * W + l] = 1.0 / cell.hz;
            if (static_cast<std::size_t>(l) < bt.count) cb.jxw[b * W + l] = cell.hx * cell.hz;
            cell.it->get_dof_indices(dofs);
            for (unsigned i = 0; i < fe.dofs_per_cell; ++i) {
                const auto [comp, j] = fe.system_to_component_index(i);
                cb.index[((b * 2 + comp) * N + lex[j]) * W + l] =
                    static_cast<std::uint32_t>(partitioner->global_to_local(dofs[i]));
            }
        }
    }
    return std::make_unique<CellBatchedElasticOperator>(std::move(cb), oc, partitioner, threads);
}

std::unique_ptr<ElasticOperator> make_elastic_operator(int degree,
                                                       const dealii::MatrixFree<2, double>& data,
                                                       const dealii::SymmetricTensor<4, 2>& c) {
    // FEEvaluation needs the degree at compile time: one instantiation per supported degree.
    switch (degree) {
        case 1: return std::make_unique<MatrixFreeElasticOperator<1>>(data, c);
        case 2: return std::make_unique<MatrixFreeElasticOperator<2>>(data, c);
        case 3: return std::make_unique<MatrixFreeElasticOperator<3>>(data, c);
        case 4: return std::make_unique<MatrixFreeElasticOperator<4>>(data, c);
        case 5: return std::make_unique<MatrixFreeElasticOperator<5>>(data, c);
        case 6: return std::make_unique<MatrixFreeElasticOperator<6>>(data, c);
        default: break;
    }
    throw std::invalid_argument("fem.degree: " + std::to_string(degree) + " is not in 1..6");
}

}  // namespace wave::fem
