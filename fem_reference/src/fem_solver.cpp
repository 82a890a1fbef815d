// The FEM reference problem (formulation.md §4): mesh, DoFs, lumped mass, source, the stability
// estimate, the central-difference time loop, receivers and snapshots, on a
// parallel::distributed::Triangulation (one or more MPI ranks, threads on each).
#include "fem/fem_reference.hpp"

#include <mpi.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include <deal.II/base/index_set.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/multithread_info.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>

#include "central_difference.hpp"
#include "elastic_operator.h"
#include "wave/sampling.hpp"
#include "wave/time_loop.hpp"

namespace wave::fem {

namespace dl = dealii;

// ---------------------------------------------------------------------------------------------
// MPI session

struct MpiSession::Impl {
    Impl(int& argc, char**& argv) : init(argc, argv, dl::numbers::invalid_unsigned_int) {}
    dl::Utilities::MPI::MPI_InitFinalize init;
};

MpiSession::MpiSession(int& argc, char**& argv) : impl_(std::make_unique<Impl>(argc, argv)) {}
MpiSession::~MpiSession() = default;
int MpiSession::rank() { return static_cast<int>(dl::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD)); }
int MpiSession::size() { return static_cast<int>(dl::Utilities::MPI::n_mpi_processes(MPI_COMM_WORLD)); }
int MpiSession::max_over_ranks(int value) { return dl::Utilities::MPI::max(value, MPI_COMM_WORLD); }

namespace {
int launcher_value(std::initializer_list<const char*> names, int fallback) {
    for (const char* n : names)
        if (const char* v = std::getenv(n); v != nullptr && *v != '\0') return std::atoi(v);
    return fallback;
}
}  // namespace

int MpiSession::launched_rank() { return launcher_value({"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"}, 0); }
int MpiSession::launched_size() { return launcher_value({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}, 1); }

// ---------------------------------------------------------------------------------------------
// Mesh size

namespace {

// x / h is a whole number (to round-off): the faces at multiples of h contain x.
bool whole_cells(double x, double h, long& k) {
    const double r = x / h;
    k = std::lround(r);
    return std::abs(r - static_cast<double>(k)) <= 1e-9 * std::max(1.0, std::abs(r));
}

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(6);
    s << v;
    return s.str();
}

}  // namespace

namespace {

// The widths of one side of a patch edge's graded region (MeshSize): K cells growing by q from
// the edge, filling m h exactly, with m the largest whole number for which the last is <= h.
std::vector<double> grading_widths(double h, int cells, double q) {
    const double qk = std::pow(q, cells);
    const double m = std::max(1.0, std::floor((qk - 1.0) / ((q - 1.0) * std::pow(q, cells - 1)) * (1.0 + 1e-12)));
    std::vector<double> w;
    double x = m * h * (q - 1.0) / (qk - 1.0);
    for (int k = 0; k < cells; ++k, x *= q) w.push_back(x);
    return w;
}

// Faces x0 + i h, i = 0..n, with each point of `edges` inside [x0, x0 + n h] graded: the uniform
// faces within m h of it replaced by the grading's (both sides, where the mesh extends).
std::vector<double> graded_faces(double x0, unsigned n, double h, const std::vector<double>& edges, int layers,
                                 double growth, const std::string& key) {
    std::vector<double> f;
    for (unsigned i = 0; i <= n; ++i) f.push_back(x0 + h * i);
    if (layers <= 1) return f;  // one cell of the grading is the uniform cell
    const std::vector<double> w = grading_widths(h, layers, growth);
    double span = 0.0;
    for (const double x : w) span += x;
    const double lo = f.front(), hi = f.back(), tol = 1e-9 * h;
    std::vector<std::pair<double, double>> taken;  // the graded spans, which must not overlap
    for (const double e : edges) {
        if (e < lo - tol || e > hi + tol) continue;
        for (const double side : {-1.0, 1.0}) {
            const double end = e + side * span;
            if (end < lo - tol || end > hi + tol) {
                if ((side < 0 && e > lo + tol) || (side > 0 && e < hi - tol))
                    throw BadInput(key + "with --edge-layers " + std::to_string(layers) + ": the graded region (" + fmt(span) + " m beside the patch "
                                   "edge " + fmt(e) + " m) does not fit between the edge and the mesh's end");
                continue;
            }
            const auto [a, b] = std::minmax(e, end);
            for (const auto& [ta, tb] : taken)
                if (a < tb - tol && b > ta + tol)
                    throw BadInput(key + "with --edge-layers " + std::to_string(layers) + ": the graded regions of the two patch edges overlap "
                                   "(each spans " + fmt(span) + " m; a smaller fem.cell_size or fewer layers)");
            taken.emplace_back(a, b);
            std::erase_if(f, [&](double x) { return x > a + tol && x < b - tol; });
            double d = 0.0;
            for (std::size_t k = 0; k + 1 < w.size(); ++k) {
                d += w[k];
                f.push_back(e + side * d);
            }
        }
    }
    std::sort(f.begin(), f.end());
    return f;
}

}  // namespace

unsigned MeshSize::locate(const std::vector<double>& faces, double x) {
    double smallest = faces.back() - faces.front();
    for (std::size_t i = 0; i + 1 < faces.size(); ++i) smallest = std::min(smallest, faces[i + 1] - faces[i]);
    const double tol = 1e-9 * smallest;
    const auto it = std::upper_bound(faces.begin(), faces.end(), x + tol);
    const long i = static_cast<long>(it - faces.begin()) - 1;
    return static_cast<unsigned>(std::clamp<long>(i, 0, static_cast<long>(faces.size()) - 2));
}

MeshSize check_mesh(const Scene& s, bool mirror_x1, int edge_layers, double edge_growth) {
    const double h = s.fem.cell_size;
    const std::string key = s.path + ": fem.cell_size: " + fmt(h) + " m ";
    long n1 = 0, n3 = 0, left = 0, right = 0;
    if (!whole_cells(s.width, h, n1) || n1 < 1)
        throw BadInput(key + "does not divide the width " + fmt(s.width) + " m into whole cells");
    if (!whole_cells(s.height, h, n3) || n3 < 1)
        throw BadInput(key + "does not divide the height " + fmt(s.height) + " m into whole cells");
    const double a = s.source.center - 0.5 * s.source.width;
    const double b = s.source.center + 0.5 * s.source.width;
    if (!whole_cells(a, h, left) || !whole_cells(b, h, right))
        throw BadInput(key + "does not put cell faces at the source patch edges x1 = " + fmt(a) +
                       " and " + fmt(b) + " m (the patch must be a union of boundary faces)");
    if (n1 > 200000 || n3 > 200000 || static_cast<double>(n1) * static_cast<double>(n3) > 4e8)
        throw BadInput(key + "gives too many cells (" + std::to_string(n1) + " x " +
                       std::to_string(n3) + ")");
    MeshSize m;
    m.n1 = static_cast<unsigned>(n1);
    m.n3 = static_cast<unsigned>(n3);
    if (mirror_x1) {
        const double half = 0.5 * s.width;
        if (std::abs(s.source.center - half) > 1e-9 * s.width)
            throw BadInput(s.path + ": --mirror-x1: source.center = " + fmt(s.source.center) +
                           " m is not the middle of the plate (" + fmt(half) +
                           " m), so the scene is not symmetric about x1 = W/2");
        long nh = 0;
        if (!whole_cells(half, h, nh) || nh < 1)
            throw BadInput(key + "does not divide domain.width / 2 = " + fmt(half) +
                           " m into whole cells (--mirror-x1)");
        m.n1 = static_cast<unsigned>(nh);
        m.x0 = half;
    }
    if (edge_layers < 0 || edge_layers > 20)
        throw BadInput("--edge-layers: " + std::to_string(edge_layers) + " is not in 0..20");
    if (!(edge_growth > 1.0 && edge_growth <= 4.0))
        throw BadInput("--edge-growth: " + fmt(edge_growth) + " is not in (1, 4]");
    m.edge_layers = edge_layers;
    m.edge_growth = edge_growth;
    m.x1_faces = graded_faces(m.x0, m.n1, h, {a, b}, edge_layers, edge_growth, key);
    m.x3_faces = graded_faces(0.0, m.n3, h, {0.0}, edge_layers, edge_growth, key);
    m.n1 = static_cast<unsigned>(m.x1_faces.size() - 1);
    m.n3 = static_cast<unsigned>(m.x3_faces.size() - 1);
    return m;
}

std::int64_t count_dofs(const Scene& s, bool mirror_x1, int edge_layers, double edge_growth) {
    const MeshSize m = check_mesh(s, mirror_x1, edge_layers, edge_growth);
    const std::int64_t p = s.fem.degree;
    return 2 * (static_cast<std::int64_t>(m.n1) * p + 1) * (static_cast<std::int64_t>(m.n3) * p + 1);
}

double estimate_memory_bytes(const Scene& s, bool mirror_x1, int edge_layers, double edge_growth) {
    // Six vectors (u, u_prev, K u, mass, 1/mass, load) with ghosts, MatrixFree's index and
    // metric data (~4 bytes per cell DoF), the DoFHandler (~16 bytes per DoF), and the
    // snapshot weights ((p+1)^2 doubles per sampling point).
    const double dofs = static_cast<double>(count_dofs(s, mirror_x1, edge_layers, edge_growth));
    const SnapshotGrid g = make_snapshot_grid(s);
    const double q = (s.fem.degree + 1.0) * (s.fem.degree + 1.0);
    const double points = s.snapshots.times.empty()
                              ? 0.0
                              : static_cast<double>(g.x1.size()) * static_cast<double>(g.x3.size());
    return dofs * (6 * 8 + 4 * 2 + 16 + 32) + points * (q * 8 + 8) + 64e6;
}

// ---------------------------------------------------------------------------------------------
// The problem

namespace {

// A value in [-1, 1) from the bits of (x, y, component): the same for a DoF whatever the MPI
// partition and DoF numbering, so one and two ranks start the stability estimate identically.
double hashed_unit(double x, double y, unsigned comp) {
    std::uint64_t h = std::bit_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull;
    h ^= std::bit_cast<std::uint64_t>(y) + 0x632BE59BD9B4E019ull + (h << 6) + (h >> 2);
    h ^= comp + 0x85EBCA77C2B2AE63ull + (h << 6) + (h >> 2);
    // splitmix64 finaliser
    h ^= h >> 30;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 27;
    h *= 0x94D049BB133111EBull;
    h ^= h >> 31;
    return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
}

std::span<double> owned(Vector& v) { return {v.begin(), v.locally_owned_size()}; }
std::span<const double> owned(const Vector& v) { return {v.begin(), v.locally_owned_size()}; }

// Fixed points evaluated through the FE shape functions of the cell that contains them: the cell
// and the shape values at the point's reference coordinates are found once; each sample is then a
// dot product with the DoF values (formulation.md §4: never point_value per step).
struct PointSampler {
    std::size_t n_shape = 0;
    std::vector<int> slot;        // per point: owned cell slot, -1 if another rank evaluates it
    std::vector<double> weights;  // per point: n_shape scalar shape values
    std::vector<double> sign1;    // per point: -1 where u1 is read through the mirror plane

    // Adds u1, u3 at point k to (a1, a3); `dofs` is [slot][component][n_shape] local indices.
    void evaluate(std::size_t k, const Vector& u, const std::vector<unsigned>& dofs, double& a1,
                  double& a3) const {
        const int c = slot[k];
        if (c < 0) return;
        const unsigned* d1 = dofs.data() + static_cast<std::size_t>(c) * 2 * n_shape;
        const unsigned* d3 = d1 + n_shape;
        const double* w = weights.data() + k * n_shape;
        double s1 = 0.0, s3 = 0.0;
        for (std::size_t j = 0; j < n_shape; ++j) {
            s1 += w[j] * u.local_element(d1[j]);
            s3 += w[j] * u.local_element(d3[j]);
        }
        a1 += sign1[k] * s1;
        a3 += s3;
    }
};

class ElasticWaveProblem final : public SteppedSolver {
public:
    ElasticWaveProblem(const Scene& scene, int threads, bool mirror_x1 = false,
                       std::string kernel = kFemKernels[0], int edge_layers = 0,
                       double edge_growth = kEdgeGrowth)
        : scene_(scene),
          comm_(MPI_COMM_WORLD),
          threads_(std::max(1, threads)),
          degree_(scene.fem.degree),
          mirror_(mirror_x1),
          mesh_(check_mesh(scene, mirror_x1, edge_layers, edge_growth)),
          h_(scene.fem.cell_size),
          tria_(comm_),
          fe_(dl::FE_Q<2>(dl::QGaussLobatto<1>(scene.fem.degree + 1)), 2),
          dof_handler_(tria_),
          mapping_(1),
          kernel_(std::move(kernel)) {
        if (std::find(kFemKernels.begin(), kFemKernels.end(), kernel_) == kFemKernels.end())
            throw BadInput("--fem-kernel: '" + kernel_ + "' is not one of " + join_choices(kFemKernels));
    }

    // The mesh, the DoFs, the matrix-free operator, the lumped mass, the source and the samplers.
    void build_model();
    [[nodiscard]] StableDt estimate_stable_dt() const;
    // The whole scene through the shared time loop (wave/time_loop.hpp), collectively.
    Results run(const RunContext& ctx, const RunOptions& options);

    // SteppedSolver
    [[nodiscard]] StableDt setup() override;
    void start(const TimePlan& plan) override;
    bool advance(double dt, StepEnergy& energy) override;
    void sample_receivers(std::span<double> u1, std::span<double> u3) override;
    void sample_snapshot(std::span<double> u1, std::span<double> u3) override;
    [[nodiscard]] std::int64_t n_unknowns() const override { return static_cast<std::int64_t>(dof_handler_.n_dofs()); }
    [[nodiscard]] double spacing() const override { return h_; }
    void add_attributes(Results& r, const LoopTiming& timing) const override;
    void sum_over_processes(std::span<double> values) const override;
    // Checkpoint: this rank's owned parts of u^n and u^{n-1} and the step.
    [[nodiscard]] bool can_checkpoint() const override { return true; }
    void save_state(StateWriter& w) const override;
    void load_state(const StateReader& r) override;
    void after_restart() override;
    [[nodiscard]] int process_rank() const override {
        return static_cast<int>(dl::Utilities::MPI::this_mpi_process(comm_));
    }
    [[nodiscard]] int process_count() const override {
        return static_cast<int>(dl::Utilities::MPI::n_mpi_processes(comm_));
    }
    void assemble_sparse(dl::SparsityPattern& pattern, dl::SparseMatrix<double>& matrix) const;

    [[nodiscard]] std::size_t n_dofs() const { return dof_handler_.n_dofs(); }
    [[nodiscard]] const ElasticOperator& op() const { return *op_; }
    [[nodiscard]] const std::string& kernel() const { return kernel_; }  // the one that runs
    [[nodiscard]] const dl::MatrixFree<2, double>& matrix_free() const { return matrix_free_; }
    [[nodiscard]] const Vector& mass() const { return mass_; }
    [[nodiscard]] const Vector& inv_mass() const { return inv_mass_; }
    void fill_hashed(Vector& v) const;

private:
    // A cell's size: h on the uniform mesh (the expression every run before the graded mesh used,
    // so its node coordinates, hence the hashed start vector and the patch DoFs, are unchanged),
    // else its own, from its vertices.
    [[nodiscard]] dl::Tensor<1, 2> cell_size(const dl::DoFHandler<2>::active_cell_iterator& cell) const {
        dl::Tensor<1, 2> d;
        if (!mesh_.graded()) {
            d[0] = d[1] = h_;
        } else {
            d[0] = cell->vertex(1)[0] - cell->vertex(0)[0];
            d[1] = cell->vertex(2)[1] - cell->vertex(0)[1];
        }
        return d;
    }
    // The support point j of a cell from its lower-left vertex and its size.
    [[nodiscard]] dl::Point<2> node(const dl::DoFHandler<2>::active_cell_iterator& cell, const dl::Point<2>& unit) const {
        const dl::Tensor<1, 2> d = cell_size(cell);
        const dl::Point<2> o = cell->vertex(0);
        return {o[0] + d[0] * unit[0], o[1] + d[1] * unit[1]};
    }
    void setup_cell_table();
    void setup_source();
    PointSampler make_sampler(const std::vector<double>& x1, const std::vector<double>& x3) const;
    // u^{n+1} from u^n (in u_) and u^{n-1} (in u_prev_, overwritten); returns the energy at n.
    StepSums step(double t, double dt);
    void impose_source(Vector& v, double value) const;
    void impose_mirror(Vector& v) const;

    const Scene& scene_;
    MPI_Comm comm_;
    int threads_;
    int degree_;
    bool mirror_;     // the half x1 >= W/2 with a mirror plane at x0 = W/2 (RunOptions::mirror_x1)
    MeshSize mesh_;
    double h_;
    dl::parallel::distributed::Triangulation<2> tria_;
    dl::FESystem<2> fe_;
    dl::DoFHandler<2> dof_handler_;
    dl::MappingQ<2> mapping_;
    dl::AffineConstraints<double> constraints_;
    dl::MatrixFree<2, double> matrix_free_;
    std::string kernel_;  // one of kFemKernels: requested, then the one that runs
    std::unique_ptr<ElasticOperator> op_;
    Vector u_, u_prev_, ku_, mass_, inv_mass_, load_;
    bool traction_ = false;
    std::vector<unsigned> source_dofs_;  // local indices of the owned patch u3 DoFs
    std::vector<double> source_weight_;  // profile(x1) at each
    std::vector<unsigned> mirror_dofs_;  // local indices of the owned u1 DoFs on the mirror plane
    // Owned cells by their (i1, i3) position on the Cartesian mesh, and their DoFs.
    std::vector<int> cell_slot_;         // n1 * n3, -1 if not owned here
    std::vector<unsigned> cell_dofs_;    // [slot][component][scalar shape], local vector indices
    std::vector<dl::Point<2>> slot_origin_;
    PointSampler receivers_;
    PointSampler snapshot_points_;
    StableDt stable_;
    std::int64_t step_ = 0;
};

void ElasticWaveProblem::build_model() {
    dl::MultithreadInfo::set_thread_limit(static_cast<unsigned>(threads_));
    // Cells of size h on [x0, W] x [0, H] (x = x1, y = x3 = depth; x0 = 0, or W/2 for the mirror
    // half); colorize gives the top face x3 = 0 the boundary id 2.
    if (!mesh_.graded()) {
        dl::GridGenerator::subdivided_hyper_rectangle(tria_, {mesh_.n1, mesh_.n3}, dl::Point<2>(mesh_.x0, 0.0),
                                                      dl::Point<2>(scene_.width, scene_.height), true);
    } else {
        // The tensor-product grading (MeshSize): the column and row widths.
        std::vector<std::vector<double>> steps(2);
        for (int d = 0; d < 2; ++d) {
            const std::vector<double>& f = d == 0 ? mesh_.x1_faces : mesh_.x3_faces;
            for (std::size_t i = 0; i + 1 < f.size(); ++i) steps[d].push_back(f[i + 1] - f[i]);
        }
        dl::GridGenerator::subdivided_hyper_rectangle(tria_, steps, dl::Point<2>(mesh_.x0, 0.0),
                                                      dl::Point<2>(scene_.width, scene_.height), true);
    }
    dof_handler_.distribute_dofs(fe_);

    dl::IndexSet relevant;
    dl::DoFTools::extract_locally_relevant_dofs(dof_handler_, relevant);
    // No constraints at all: the faces are free and the patch DoFs are overwritten after each
    // update (MatrixFree only handles homogeneous constraints, formulation.md §4).
    constraints_.reinit(relevant);
    constraints_.close();

    typename dl::MatrixFree<2, double>::AdditionalData data;
    data.tasks_parallel_scheme = dl::MatrixFree<2, double>::AdditionalData::partition_partition;
    data.mapping_update_flags = dl::update_gradients | dl::update_JxW_values;
    matrix_free_.reinit(mapping_, dof_handler_, constraints_, dl::QGaussLobatto<1>(degree_ + 1), data);

    const Material& m = scene_.material;
    const dl::SymmetricTensor<4, 2> c = orthotropic_stiffness(m.C11, m.C13, m.C33, m.C55);
    if (kernel_ == "own") {
        std::string why_not;
        op_ = make_cell_batched_operator(degree_, matrix_free_, c, threads_, why_not);
        // Every rank decides alike on the mesh except for a rank without cells: agree on it.
        const bool everywhere = dl::Utilities::MPI::min(op_ ? 1 : 0, comm_) == 1;
        if (!everywhere) {
            if (dl::Utilities::MPI::this_mpi_process(comm_) == 0)
                std::fprintf(stderr, "fem_solver: the own kernel does not apply (%s): deal.II's "
                             "MatrixFree operator runs instead\n",
                             why_not.empty() ? "on another rank" : why_not.c_str());
            op_.reset();
            kernel_ = "deal.ii";
        }
    }
    if (!op_) op_ = make_elastic_operator(degree_, matrix_free_, c);
    for (Vector* v : {&u_, &u_prev_, &ku_, &mass_, &inv_mass_, &load_}) matrix_free_.initialize_dof_vector(*v);
    op_->lumped_mass(mass_, m.rho);
    {
        auto mo = owned(mass_);
        auto io = owned(inv_mass_);
        for (std::size_t i = 0; i < mo.size(); ++i) io[i] = 1.0 / mo[i];
    }
    setup_cell_table();
    setup_source();
    if (mirror_) {
        // The u1 DoFs on the plane x1 = x0: a zero inverse mass keeps them at their initial zero
        // through every update (u^{n+1} = 2 u^n - u^{n-1}), and restricts the stability estimate
        // to the operator the loop advances.
        const auto& unit = fe_.base_element(0).get_unit_support_points();
        const dl::IndexSet& own = dof_handler_.locally_owned_dofs();
        const auto& part = *u_.get_partitioner();
        std::vector<dl::types::global_dof_index> dofs(fe_.dofs_per_cell);
        for (const auto& cell : dof_handler_.active_cell_iterators()) {
            if (!cell->is_locally_owned() || !cell->at_boundary()) continue;
            cell->get_dof_indices(dofs);
            for (unsigned i = 0; i < fe_.dofs_per_cell; ++i) {
                const auto [comp, j] = fe_.system_to_component_index(i);
                if (comp == 0 && node(cell, unit[j])[0] <= mesh_.x0 + 1e-9 * h_ && own.is_element(dofs[i]))
                    mirror_dofs_.push_back(part.global_to_local(dofs[i]));
            }
        }
        std::sort(mirror_dofs_.begin(), mirror_dofs_.end());
        mirror_dofs_.erase(std::unique(mirror_dofs_.begin(), mirror_dofs_.end()), mirror_dofs_.end());
        for (const unsigned i : mirror_dofs_) inv_mass_.local_element(i) = 0.0;
    }
    std::vector<double> rx1, rx3;
    for (const Receiver& r : scene_.receivers) rx1.push_back(r.x1), rx3.push_back(r.x3);
    receivers_ = make_sampler(rx1, rx3);
}

void ElasticWaveProblem::setup_cell_table() {
    const auto& part = *u_.get_partitioner();
    const unsigned ns = fe_.base_element(0).dofs_per_cell;
    cell_slot_.assign(static_cast<std::size_t>(mesh_.n1) * mesh_.n3, -1);
    std::vector<dl::types::global_dof_index> dofs(fe_.dofs_per_cell);
    for (const auto& cell : dof_handler_.active_cell_iterators()) {
        if (!cell->is_locally_owned()) continue;
        const dl::Point<2> c = cell->center();
        const std::size_t i1 = mesh_.graded() ? MeshSize::locate(mesh_.x1_faces, c[0])
                                              : static_cast<std::size_t>(std::floor((c[0] - mesh_.x0) / h_));
        const std::size_t i3 = mesh_.graded() ? MeshSize::locate(mesh_.x3_faces, c[1])
                                              : static_cast<std::size_t>(std::floor(c[1] / h_));
        const int slot = static_cast<int>(slot_origin_.size());
        cell_slot_[i3 * mesh_.n1 + i1] = slot;
        slot_origin_.push_back(cell->vertex(0));
        cell->get_dof_indices(dofs);
        const std::size_t base = cell_dofs_.size();
        cell_dofs_.resize(base + 2 * ns);
        for (unsigned i = 0; i < fe_.dofs_per_cell; ++i) {
            const auto [comp, j] = fe_.system_to_component_index(i);
            cell_dofs_[base + comp * ns + j] = part.global_to_local(dofs[i]);
        }
    }
}

PointSampler ElasticWaveProblem::make_sampler(const std::vector<double>& x1,
                                              const std::vector<double>& x3) const {
    const auto& fe_q = fe_.base_element(0);
    PointSampler s;
    s.n_shape = fe_q.dofs_per_cell;
    s.slot.assign(x1.size(), -1);
    s.weights.assign(x1.size() * s.n_shape, 0.0);
    s.sign1.assign(x1.size(), 1.0);
    for (std::size_t k = 0; k < x1.size(); ++k) {
        // A point left of the mirror plane reads its image (u1 odd, u3 even about it).
        const bool image = mirror_ && x1[k] < mesh_.x0;
        const double px1 = image ? 2.0 * mesh_.x0 - x1[k] : x1[k];
        s.sign1[k] = image ? -1.0 : 1.0;
        // The Cartesian mesh locates the cell directly; a point on a face belongs to the cell
        // after it (the last cell at the far faces).
        std::size_t i1 = 0, i3 = 0;
        if (!mesh_.graded()) {
            i1 = static_cast<std::size_t>(std::clamp<long>(static_cast<long>(std::floor((px1 - mesh_.x0) / h_)), 0, mesh_.n1 - 1));
            i3 = static_cast<std::size_t>(std::clamp<long>(static_cast<long>(std::floor(x3[k] / h_)), 0, mesh_.n3 - 1));
        } else {
            i1 = MeshSize::locate(mesh_.x1_faces, px1);
            i3 = MeshSize::locate(mesh_.x3_faces, x3[k]);
        }
        const int slot = cell_slot_[i3 * mesh_.n1 + i1];
        if (slot < 0) continue;
        const dl::Point<2>& o = slot_origin_[static_cast<std::size_t>(slot)];
        const double hx = mesh_.graded() ? mesh_.x1_faces[i1 + 1] - mesh_.x1_faces[i1] : h_;
        const double hz = mesh_.graded() ? mesh_.x3_faces[i3 + 1] - mesh_.x3_faces[i3] : h_;
        const dl::Point<2> ref(std::clamp((px1 - o[0]) / hx, 0.0, 1.0),
                               std::clamp((x3[k] - o[1]) / hz, 0.0, 1.0));
        s.slot[k] = slot;
        for (std::size_t j = 0; j < s.n_shape; ++j)
            s.weights[k * s.n_shape + j] = fe_q.shape_value(static_cast<unsigned>(j), ref);
    }
    return s;
}

void ElasticWaveProblem::setup_source() {
    traction_ = scene_.source.kind == SourceKind::traction;
    const auto& fe_q = fe_.base_element(0);
    const auto& unit = fe_q.get_unit_support_points();
    const dl::IndexSet& own = dof_handler_.locally_owned_dofs();
    const auto& part = *u_.get_partitioner();
    std::vector<dl::types::global_dof_index> dofs(fe_.dofs_per_cell);
    if (!traction_) {
        // Displacement source (S15): the u3 DoFs at the support points on the patch of the top
        // face, weighted by the profile; the owner of each overwrites it.
        std::vector<std::pair<dl::types::global_dof_index, double>> found;
        for (const auto& cell : dof_handler_.active_cell_iterators()) {
            if (!cell->is_locally_owned() || !cell->at_boundary()) continue;
            cell->get_dof_indices(dofs);
            for (unsigned i = 0; i < fe_.dofs_per_cell; ++i) {
                const auto [comp, j] = fe_.system_to_component_index(i);
                const dl::Point<2> x = node(cell, unit[j]);
                const double x1 = x[0], x3 = x[1];
                if (comp != 1 || x3 > 1e-9 * h_ || !scene_.source.on_patch(x1) || !own.is_element(dofs[i]))
                    continue;
                found.emplace_back(dofs[i], scene_.source.profile_at(x1));
            }
        }
        std::sort(found.begin(), found.end());
        found.erase(std::unique(found.begin(), found.end(),
                                [](const auto& a, const auto& b) { return a.first == b.first; }),
                    found.end());
        for (const auto& [g, w] : found) {
            source_dofs_.push_back(part.global_to_local(g));
            source_weight_.push_back(w);
        }
        return;
    }
    // Traction source: sigma33(x1, 0, t) = -p(t) profile(x1) on the patch. The outward normal of
    // the top face is -e3, so the traction sigma.n = +p e3 pushes into the body; its load vector
    // is g_i = int_patch phi_i^(3) profile dx1, and f(t) = p(t) g. The patch edges are faces, so the
    // integrand is smooth on every face and Gauss(p+2) integrates it accurately.
    dl::QGauss<1> qf(degree_ + 2);
    dl::FEFaceValues<2> fv(mapping_, fe_, qf, dl::update_values | dl::update_quadrature_points | dl::update_JxW_values);
    dl::Vector<double> local(fe_.dofs_per_cell);
    load_ = 0.0;
    for (const auto& cell : dof_handler_.active_cell_iterators()) {
        if (!cell->is_locally_owned() || !cell->at_boundary()) continue;
        for (const unsigned f : cell->face_indices()) {
            if (!cell->face(f)->at_boundary() || cell->face(f)->boundary_id() != 2) continue;
            fv.reinit(cell, f);
            local = 0.0;
            for (unsigned q = 0; q < qf.size(); ++q) {
                const double w = scene_.source.profile_at(fv.quadrature_point(q)[0]) * fv.JxW(q);
                if (w == 0.0) continue;
                for (unsigned i = 0; i < fe_.dofs_per_cell; ++i)
                    local[i] += fv.shape_value_component(i, q, 1) * w;
            }
            cell->get_dof_indices(dofs);
            for (unsigned i = 0; i < fe_.dofs_per_cell; ++i)
                if (local[i] != 0.0) load_(dofs[i]) += local[i];
        }
    }
    load_.compress(dl::VectorOperation::add);
}

void ElasticWaveProblem::fill_hashed(Vector& v) const {
    const auto& unit = fe_.base_element(0).get_unit_support_points();
    const dl::IndexSet& own = dof_handler_.locally_owned_dofs();
    std::vector<dl::types::global_dof_index> dofs(fe_.dofs_per_cell);
    v = 0.0;
    for (const auto& cell : dof_handler_.active_cell_iterators()) {
        if (!cell->is_locally_owned()) continue;
        cell->get_dof_indices(dofs);
        for (unsigned i = 0; i < fe_.dofs_per_cell; ++i) {
            if (!own.is_element(dofs[i])) continue;
            const auto [comp, j] = fe_.system_to_component_index(i);
            const dl::Point<2> x = node(cell, unit[j]);
            v(dofs[i]) = hashed_unit(x[0], x[1], comp);
        }
    }
}

void ElasticWaveProblem::impose_source(Vector& v, double value) const {
    for (std::size_t k = 0; k < source_dofs_.size(); ++k)
        v.local_element(source_dofs_[k]) = value * source_weight_[k];
}

void ElasticWaveProblem::impose_mirror(Vector& v) const {
    for (const unsigned i : mirror_dofs_) v.local_element(i) = 0.0;
}

StableDt ElasticWaveProblem::estimate_stable_dt() const {
    // lambda_max of A = M^-1 K with the patch's u3 DoFs held at zero (the operator the time loop
    // advances), by the shared Lanczos estimate in the M inner product (A is self-adjoint in it)
    // over this rank's DoFs: the dot product sums over the ranks, the operator exchanges ghosts.
    Vector x, y;
    matrix_free_.initialize_dof_vector(x);
    matrix_free_.initialize_dof_vector(y);
    fill_hashed(x);
    impose_source(x, 0.0);
    impose_mirror(x);
    const auto start = owned(x);
    const ApplyOperator apply = [&](std::span<const double> in, std::span<double> out) {
        std::copy(in.begin(), in.end(), x.begin());
        op_->vmult(y, x);
        y.scale(inv_mass_);
        impose_source(y, 0.0);
        const auto py = owned(y);
        std::copy(py.begin(), py.end(), out.begin());
    };
    const auto m = owned(mass_);
    const DotProduct mdot = [&](std::span<const double> a, std::span<const double> b) {
        double s = 0.0;
        for (std::size_t i = 0; i < m.size(); ++i) s += m[i] * a[i] * b[i];
        return dl::Utilities::MPI::sum(s, comm_);
    };
    LanczosOptions o;
    o.safety = PowerIterationOptions{}.safety;  // the same safety factor as the other solvers
    return estimate_stable_dt_lanczos({start.begin(), start.end()}, apply, mdot, o);
}

StepSums ElasticWaveProblem::step(double t, double dt) {
    // ku_ is zero here (as initialised, and the update below zeroes it as it reads it).
    op_->vmult_into_zero(ku_, u_);
    const TimeFunction& tf = scene_.source.time_function;
    StepSums e = central_difference_update(
        owned(u_), owned(ku_), owned(mass_), owned(inv_mass_),
        traction_ ? owned(load_) : std::span<const double>{}, traction_ ? tf.value(t) : 0.0, dt,
        owned(u_prev_), threads_, true);
    if (!traction_) {
        // The patch's u3 DoFs follow s(t) profile(x1): overwrite the computed u^{n+1} and
        // replace their kinetic energy with that of the prescribed motion.
        const double before = tf.value(t - dt), after = tf.value(t + dt);
        const double kin = 0.125 / (dt * dt);
        for (std::size_t k = 0; k < source_dofs_.size(); ++k) {
            const unsigned i = source_dofs_[k];
            const double w = source_weight_[k], m = mass_.local_element(i);
            const double computed = u_prev_.local_element(i);
            const double next = after * w, prev = before * w;
            e.kinetic += kin * m * ((next - prev) * (next - prev) - (computed - prev) * (computed - prev));
            u_prev_.local_element(i) = next;
        }
    }
    u_.swap(u_prev_);
    u_.update_ghost_values();
    return e;
}

StableDt ElasticWaveProblem::setup() {
    build_model();
    if (!scene_.snapshots.times.empty()) {
        // Snapshot sampling on the common grid, set up once.
        const SnapshotGrid grid = make_snapshot_grid(scene_);
        std::vector<double> px1, px3;
        for (double z : grid.x3)
            for (double x : grid.x1) px1.push_back(x), px3.push_back(z);
        snapshot_points_ = make_sampler(px1, px3);
    }
    stable_ = estimate_stable_dt();
    return stable_;
}

void ElasticWaveProblem::start(const TimePlan& plan) {
    // At rest; the patch at s(0) (and s(-dt) before it).
    const TimeFunction& tf = scene_.source.time_function;
    u_ = 0.0;
    u_prev_ = 0.0;
    if (!traction_) {
        impose_source(u_, tf.value(0.0));
        impose_source(u_prev_, tf.value(-plan.dt));
    }
    u_.update_ghost_values();
    step_ = 0;
}

bool ElasticWaveProblem::advance(double dt, StepEnergy& energy) {
    const StepSums local = step(static_cast<double>(step_) * dt, dt);
    ++step_;
    // This rank's part (the loop sums over ranks); the mirror half's energy is half the body's.
    const double body = mirror_ ? 2.0 : 1.0;
    energy.kinetic = body * local.kinetic;
    energy.strain = body * local.strain;
    energy.norm = energy.strain + energy.kinetic;
    return true;
}

void ElasticWaveProblem::sample_receivers(std::span<double> u1, std::span<double> u3) {
    for (std::size_t k = 0; k < u1.size(); ++k) {
        u1[k] = 0.0, u3[k] = 0.0;  // a point another rank owns stays 0 here
        receivers_.evaluate(k, u_, cell_dofs_, u1[k], u3[k]);
    }
}

void ElasticWaveProblem::sample_snapshot(std::span<double> u1, std::span<double> u3) {
    for (std::size_t j = 0; j < u1.size(); ++j) {
        u1[j] = 0.0, u3[j] = 0.0;
        snapshot_points_.evaluate(j, u_, cell_dofs_, u1[j], u3[j]);
    }
}

void ElasticWaveProblem::save_state(StateWriter& w) const {
    w.f64("fem.u", owned(u_));
    w.f64("fem.u_prev", owned(u_prev_));
    w.i64("fem.step", step_);
}

void ElasticWaveProblem::load_state(const StateReader& r) {
    r.f64_into("fem.u", owned(u_));
    r.f64_into("fem.u_prev", owned(u_prev_));
    step_ = r.i64_scalar("fem.step");
}

void ElasticWaveProblem::after_restart() { u_.update_ghost_values(); }

void ElasticWaveProblem::sum_over_processes(std::span<double> values) const {
    if (!values.empty() && dl::Utilities::MPI::n_mpi_processes(comm_) > 1)
        MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM, comm_);
}

Results ElasticWaveProblem::run(const RunContext& ctx, const RunOptions& options) {
    RunContext c = ctx;
    c.quiet = ctx.quiet || dl::Utilities::MPI::this_mpi_process(comm_) != 0;  // rank 0 speaks for all
    TimeLoopOptions o;
    o.dt_override = options.dt_override;
    return run_time_loop(*this, scene_, c, "fem", o);
}

void ElasticWaveProblem::add_attributes(Results& r, const LoopTiming& timing) const {
    r.set("threads", static_cast<std::int64_t>(threads_));  // per rank
    r.set("degree", static_cast<std::int64_t>(degree_));
    r.set("cell_size", h_);
    r.set("edge_layers", static_cast<std::int64_t>(mesh_.edge_layers));
    r.set("edge_growth", mesh_.edge_growth);
    double smallest = h_;
    for (const std::vector<double>* f : {&mesh_.x1_faces, &mesh_.x3_faces})
        for (std::size_t i = 0; i + 1 < f->size(); ++i) smallest = std::min(smallest, (*f)[i + 1] - (*f)[i]);
    r.set("min_cell_size", smallest);
    r.set("mesh", mesh_.graded() ? "tensor product graded towards the patch edges: " +
                                       std::to_string(mesh_.edge_layers) + " layers, growth " + fmt(mesh_.edge_growth)
                                 : std::string("uniform"));
    r.set("n_cells", static_cast<std::int64_t>(tria_.n_global_active_cells()));
    r.set("mpi_ranks", static_cast<std::int64_t>(dl::Utilities::MPI::n_mpi_processes(comm_)));
    r.set("quadrature", std::string("gauss_lobatto"));
    r.set("fem_kernel", kernel_);
    r.set("symmetry", std::string(mirror_ ? "mirror_x1: the half x1 >= W/2 computed, mirror plane at W/2 (u1 = 0)"
                                          : "none: the whole plate computed"));
    r.set("dof_updates_per_s", timing.stepping_s > 0.0 ? static_cast<double>(dof_handler_.n_dofs()) *
                                                             static_cast<double>(timing.n_steps) / timing.stepping_s
                                                       : 0.0);
}

void ElasticWaveProblem::assemble_sparse(dl::SparsityPattern& pattern,
                                         dl::SparseMatrix<double>& matrix) const {
    if (dl::Utilities::MPI::n_mpi_processes(comm_) != 1)
        throw std::runtime_error("fem: the sparse stiffness is assembled on one rank only");
    // The same bilinear form on the same Gauss-Lobatto points as the matrix-free kernel.
    dl::DynamicSparsityPattern dsp(dof_handler_.n_dofs());
    dl::DoFTools::make_sparsity_pattern(dof_handler_, dsp, constraints_, false);
    pattern.copy_from(dsp);
    matrix.reinit(pattern);
    const Material& m = scene_.material;
    const dl::SymmetricTensor<4, 2> c = orthotropic_stiffness(m.C11, m.C13, m.C33, m.C55);
    dl::QGaussLobatto<2> q(degree_ + 1);
    dl::FEValues<2> fv(mapping_, fe_, q, dl::update_gradients | dl::update_JxW_values);
    const dl::FEValuesExtractors::Vector disp(0);
    const unsigned nd = fe_.dofs_per_cell;
    dl::FullMatrix<double> local(nd, nd);
    std::vector<dl::types::global_dof_index> dofs(nd);
    std::vector<dl::SymmetricTensor<2, 2>> eps(nd);
    for (const auto& cell : dof_handler_.active_cell_iterators()) {
        fv.reinit(cell);
        local = 0.0;
        for (unsigned qp = 0; qp < q.size(); ++qp) {
            for (unsigned i = 0; i < nd; ++i) eps[i] = fv[disp].symmetric_gradient(i, qp);
            for (unsigned j = 0; j < nd; ++j) {
                const dl::SymmetricTensor<2, 2> sigma = c * eps[j];
                for (unsigned i = 0; i < nd; ++i) local(i, j) += (eps[i] * sigma) * fv.JxW(qp);
            }
        }
        cell->get_dof_indices(dofs);
        constraints_.distribute_local_to_global(local, dofs, matrix);
    }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Entry points

Results run(const Scene& scene, const RunContext& ctx, const RunOptions& options) {
    ElasticWaveProblem problem(scene, ctx.threads, options.mirror_x1, options.kernel, options.edge_layers,
                               options.edge_growth);
    return problem.run(ctx, options);
}

StableDt stable_dt(const Scene& scene, int threads, const std::string& kernel, int edge_layers) {
    ElasticWaveProblem problem(scene, threads, false, kernel, edge_layers);
    problem.build_model();
    return problem.estimate_stable_dt();
}

OperatorComparison compare_matrix_free_with_sparse(const Scene& scene) {
    ElasticWaveProblem problem(scene, 1);
    problem.build_model();
    dl::SparsityPattern pattern;
    dl::SparseMatrix<double> matrix;
    problem.assemble_sparse(pattern, matrix);
    Vector x, y;
    problem.matrix_free().initialize_dof_vector(x);
    problem.matrix_free().initialize_dof_vector(y);
    problem.fill_hashed(x);
    problem.op().vmult(y, x);
    dl::Vector<double> xs(problem.n_dofs()), ys(problem.n_dofs());
    for (std::size_t i = 0; i < problem.n_dofs(); ++i) xs[i] = x[i];
    matrix.vmult(ys, xs);
    OperatorComparison r;
    r.n_dofs = problem.n_dofs();
    for (std::size_t i = 0; i < problem.n_dofs(); ++i) {
        r.max_abs_difference = std::max(r.max_abs_difference, std::abs(y[i] - ys[i]));
        r.max_abs_value = std::max(r.max_abs_value, std::abs(y[i]));
    }
    r.relative = r.max_abs_difference / r.max_abs_value;
    // A second vector: x with its entries reversed in position (still partition-independent).
    Vector z, kz;
    problem.matrix_free().initialize_dof_vector(z);
    problem.matrix_free().initialize_dof_vector(kz);
    for (std::size_t i = 0; i < problem.n_dofs(); ++i) z[i] = x[problem.n_dofs() - 1 - i];
    problem.op().vmult(kz, z);
    r.asymmetry = std::abs(x * kz - z * y) / (x.l2_norm() * kz.l2_norm());
    return r;
}

KernelComparison compare_own_kernel_with_dealii(const Scene& scene, int threads, int edge_layers,
                                                double edge_growth) {
    ElasticWaveProblem own(scene, threads, false, "own", edge_layers, edge_growth);
    own.build_model();
    ElasticWaveProblem ref(scene, 1, false, "deal.ii", edge_layers, edge_growth);
    ref.build_model();
    KernelComparison r;
    r.n_dofs = own.n_dofs();
    r.own_applies = own.kernel() == "own";
    if (!r.own_applies) {
        r.why_not = "the own kernel refused the mesh";
        return r;
    }
    // The two problems have the same mesh, partition and DoF numbering (both built from the
    // scene alike), so vectors of one are vectors of the other.
    Vector x, y_own, y_ref;
    ref.matrix_free().initialize_dof_vector(x);
    ref.matrix_free().initialize_dof_vector(y_ref);
    own.matrix_free().initialize_dof_vector(y_own);
    ref.fill_hashed(x);
    ref.op().vmult(y_ref, x);
    Vector x_own;
    own.matrix_free().initialize_dof_vector(x_own);
    x_own.copy_locally_owned_data_from(x);
    own.op().vmult(y_own, x_own);
    const MPI_Comm comm = MPI_COMM_WORLD;
    const auto relative = [&](const Vector& a, const Vector& b) {
        double diff = 0.0, scale = 0.0;
        for (std::size_t i = 0; i < b.locally_owned_size(); ++i) {
            diff = std::max(diff, std::abs(a.local_element(i) - b.local_element(i)));
            scale = std::max(scale, std::abs(b.local_element(i)));
        }
        return dl::Utilities::MPI::max(diff, comm) / dl::Utilities::MPI::max(scale, comm);
    };
    r.stiffness_relative = relative(y_own, y_ref);
    r.mass_relative = relative(own.mass(), ref.mass());
    const auto bits = [](const Vector& v) {  // FNV-1a over this rank's entries' bits
        std::uint64_t h = 14695981039346656037ULL;
        for (std::size_t i = 0; i < v.locally_owned_size(); ++i) {
            h ^= std::bit_cast<std::uint64_t>(v.local_element(i));
            h *= 1099511628211ULL;
        }
        return h;
    };
    r.own_bits = bits(y_own);
    Vector y_zero;
    own.matrix_free().initialize_dof_vector(y_zero);
    own.op().vmult_into_zero(y_zero, x_own);
    r.into_zero_identical = dl::Utilities::MPI::min(bits(y_zero) == r.own_bits ? 1 : 0, comm) == 1;
    return r;
}

struct StepBenchmark::Impl {
    Impl(const Scene& scene, Stiffness s, int n_threads)
        : problem(scene, n_threads, false, s == Stiffness::dealii_matrix_free ? "deal.ii" : kFemKernels[0]),
          stiffness(s), threads(std::max(1, n_threads)) {
        problem.build_model();
        // A fixed, stable step: half the Courant-Friedrichs-Lewy-like bound h / (c p^2); the
        // benchmark measures the cost of a step, not its accuracy.
        const double p = scene.fem.degree;
        dt_ = 0.5 * scene.fem.cell_size / (scene.material.c_max() * p * p);
        problem.matrix_free().initialize_dof_vector(u);
        problem.matrix_free().initialize_dof_vector(prev);
        problem.matrix_free().initialize_dof_vector(ku);
        problem.fill_hashed(u);
        u *= 1e-9;
        prev = u;
        u.update_ghost_values();
        if (stiffness == Stiffness::sparse) {
            problem.assemble_sparse(pattern, matrix);
            const std::size_t n = problem.n_dofs();
            us.reinit(n), prevs.reinit(n), kus.reinit(n), ms.reinit(n), ims.reinit(n);
            for (std::size_t i = 0; i < n; ++i) {
                us[i] = u[i];
                prevs[i] = prev[i];
                ms[i] = problem.mass()[i];
                ims[i] = problem.inv_mass()[i];
            }
        }
    }
    void step() {
        if (stiffness != Stiffness::sparse) {
            problem.op().vmult_into_zero(ku, u);
            last = central_difference_update(owned(u), owned(ku), owned(problem.mass()),
                                             owned(problem.inv_mass()), {}, 0.0, dt_, owned(prev), threads,
                                             true);
            u.swap(prev);
            u.update_ghost_values();
        } else {
            matrix.vmult(kus, us);
            const std::size_t n = us.size();
            last = central_difference_update({us.begin(), n}, {kus.begin(), n}, {ms.begin(), n},
                                             {ims.begin(), n}, {}, 0.0, dt_, {prevs.begin(), n}, threads);
            us.swap(prevs);
        }
    }
    ElasticWaveProblem problem;
    Stiffness stiffness;
    int threads;
    double dt_ = 0.0;
    Vector u, prev, ku;
    dl::SparsityPattern pattern;
    dl::SparseMatrix<double> matrix;
    dl::Vector<double> us, prevs, kus, ms, ims;
    StepSums last;
};

StepBenchmark::StepBenchmark(const Scene& scene, Stiffness stiffness, int threads)
    : impl_(std::make_unique<Impl>(scene, stiffness, threads)) {}
StepBenchmark::~StepBenchmark() = default;
void StepBenchmark::step() { impl_->step(); }
void StepBenchmark::apply_stiffness() {
    if (impl_->stiffness == Stiffness::sparse)
        throw std::logic_error("StepBenchmark::apply_stiffness: matrix-free stiffness only");
    impl_->problem.op().vmult(impl_->ku, impl_->u);
    impl_->last.strain = impl_->ku.local_element(0);
}
std::size_t StepBenchmark::n_dofs() const { return impl_->problem.n_dofs(); }
double StepBenchmark::dt() const { return impl_->dt_; }
double StepBenchmark::checksum() const { return impl_->last.strain + impl_->last.kinetic; }

}  // namespace wave::fem
