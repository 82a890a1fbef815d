#include "efit/solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif
#include <omp.h>


namespace efit {

namespace {

std::string fmt(double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", x);
    return buf;
}

// Node grids of the two velocity components (and of the displacements integrated from them).
wave::RegularGrid v1_grid(const Layout& g, double h, double x0) {
    return {x0, 0.5 * h, h, h, g.n1 + 1, g.n3};
}
wave::RegularGrid v3_grid(const Layout& g, double h, double x0) {
    return {x0 + 0.5 * h, 0.0, h, h, g.n1, g.n3 + 1};
}

// Quadrature weight of each velocity node: 1, or 1/2 on a face (half a control volume).
std::vector<double> node_weights(const Layout& g) {
    std::vector<double> w;
    w.reserve(static_cast<std::size_t>(g.v1_size() + g.v3_size()));
    for (std::int64_t k = 0; k < g.n3; ++k)
        for (std::int64_t i = 0; i <= g.n1; ++i) w.push_back(i == 0 || i == g.n1 ? 0.5 : 1.0);
    for (std::int64_t k = 0; k <= g.n3; ++k)
        for (std::int64_t i = 0; i < g.n1; ++i) w.push_back(k == 0 || k == g.n3 ? 0.5 : 1.0);
    return w;
}

// Ahead of the wave fronts the leap-frog spreads ever smaller values (the numerical domain of
// dependence grows by a cell per half step) until they are subnormal, and subnormal arithmetic is
// some 100 times slower on x86. Values below 1e-308 of anything are physically zero here, so the
// time loop runs with flush-to-zero / denormals-are-zero on every OpenMP thread (restored after).
class FlushSubnormals {
public:
    FlushSubnormals() {
#if defined(__SSE2__)
        saved_ = _mm_getcsr();
#pragma omp parallel
        _mm_setcsr(_mm_getcsr() | 0x8040u);  // FTZ (bit 15) | DAZ (bit 6)
#endif
    }
    ~FlushSubnormals() {
#if defined(__SSE2__)
        const unsigned int saved = saved_;
#pragma omp parallel
        _mm_setcsr(saved);
#endif
    }
    FlushSubnormals(const FlushSubnormals&) = delete;
    FlushSubnormals& operator=(const FlushSubnormals&) = delete;

private:
    unsigned int saved_ = 0;
};

}  // namespace

std::int64_t cells_along(double length, double h, const char* what) {
    const double r = length / h;
    const auto n = static_cast<std::int64_t>(std::llround(r));
    if (n < 2 || std::abs(r - static_cast<double>(n)) > 1e-6 * std::max(1.0, r))
        throw wave::BadInput(std::string("efit.spacing / --spacing: ") + fmt(h) + " m does not divide " +
                             what + " = " + fmt(length) +
                             " m into a whole number (>= 2) of cells; the free faces must be cell faces");
    return n;
}

wave::BilinearStencil face_stencil(const wave::RegularGrid& grid, double x1, double x3) {
    auto axis = [](double x, double origin, double h, std::int64_t n, std::int64_t& i, double& f) {
        const double s = (x - origin) / h;
        i = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(s)), 0, n - 2);
        f = s - static_cast<double>(i);  // outside [0, 1] only within half a cell of a face
    };
    std::int64_t i = 0, k = 0;
    double f1 = 0.0, f3 = 0.0;
    axis(x1, grid.origin1, grid.h1, grid.n1, i, f1);
    axis(x3, grid.origin3, grid.h3, grid.n3, k, f3);
    wave::BilinearStencil s;
    const std::int64_t base = k * grid.n1 + i;
    s.index = {base, base + 1, base + grid.n1, base + grid.n1 + 1};
    s.weight = {(1 - f1) * (1 - f3), f1 * (1 - f3), (1 - f1) * f3, f1 * f3};
    return s;
}

wave::StableDt estimate_efit_stable_dt(const Layout& g, const Stiffness& c, double rho, double h) {
    const auto n_v1 = static_cast<std::size_t>(g.v1_size());
    const auto n_v3 = static_cast<std::size_t>(g.v3_size());
    const std::size_t n = n_v1 + n_v3;
    std::vector<double> t11(static_cast<std::size_t>(g.normal_size())), t33(t11.size()),
        t13(static_cast<std::size_t>(g.shear_size()));
    // y = M^-1 K x with K = D^T C D the stiffness of the second-order form: the stress kernel with
    // dt = 1 from T = 0 gives C D x, the velocity kernel with dt = 1 from v = 0 gives -M^-1 K x.
    // x and y hold [v1 | v3], the layout of the two velocity fields.
    const wave::ApplyOperator apply = [&](std::span<const double> x, std::span<double> y) {
        std::fill(t11.begin(), t11.end(), 0.0);
        std::fill(t33.begin(), t33.end(), 0.0);
        std::fill(t13.begin(), t13.end(), 0.0);
        (void)update_stress(g, c, 1.0 / h, x.first(n_v1), x.subspan(n_v1), t11, t33, t13, false);
        std::fill(y.begin(), y.end(), 0.0);
        (void)update_velocity(g, -1.0 / (rho * h), t11, t33, t13, TopBoundary{}, y.first(n_v1),
                              y.subspan(n_v1), false);
    };
    wave::PowerIterationOptions o;
    o.weights = node_weights(g);  // the operator is self-adjoint in the mass inner product
    // Start near the top of the spectrum: the grid-scale (checkerboard) mode of both components,
    // with the v3 sign that gives the larger Rayleigh quotient, plus 0.1 % noise so that no
    // eigenvector is missing from the start.
    std::mt19937_64 rng(o.seed);
    std::uniform_real_distribution<double> u(-1e-3, 1e-3);
    std::vector<double> noise(n);
    for (double& v : noise) v = u(rng);
    auto start = [&](double sign) {
        std::vector<double> x(n);
        std::size_t p = 0;
        for (std::int64_t k = 0; k < g.n3; ++k)
            for (std::int64_t i = 0; i <= g.n1; ++i, ++p) x[p] = ((i + k) % 2 ? -1.0 : 1.0) + noise[p];
        for (std::int64_t k = 0; k <= g.n3; ++k)
            for (std::int64_t i = 0; i < g.n1; ++i, ++p)
                x[p] = sign * ((i + k) % 2 ? -1.0 : 1.0) + noise[p];
        return x;
    };
    auto rayleigh = [&](const std::vector<double>& x) {
        std::vector<double> y(n);
        apply(x, y);
        double num = 0.0, den = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            num += o.weights[i] * x[i] * y[i];
            den += o.weights[i] * x[i] * x[i];
        }
        return num / den;
    };
    std::vector<double> plus = start(1.0), minus = start(-1.0);
    o.start = rayleigh(plus) >= rayleigh(minus) ? std::move(plus) : std::move(minus);
    return wave::estimate_stable_dt(n, apply, o);
}

wave::StableDt homogeneous_grid_stable_dt(const Stiffness& c, double rho, double h, double safety) {
    const double s = 0.5 * (c.C11 + c.C33) + c.C55, d = 0.5 * (c.C11 - c.C33), x = c.C13 + c.C55;
    const double lambda = 4.0 / (rho * h * h) * (s + std::sqrt(d * d + x * x));
    wave::StableDt out = wave::stable_dt_from_lambda(lambda, safety, 0);
    out.method = "homogeneous_grid_exact";
    return out;
}

double estimate_memory_bytes(const wave::Scene& s, bool mirror_x1) {
    const double h = s.efit.spacing;
    const double n1 = std::ceil((mirror_x1 ? 0.5 : 1.0) * s.width / h), n3 = std::ceil(s.height / h);
    const double fields = 2 * n1 * n3 + (n1 + 1) * (n3 + 1) + (n1 + 1) * n3 + n1 * (n3 + 1);
    const double velocities = (n1 + 1) * n3 + n1 * (n3 + 1);
    double bytes = 8.0 * fields;
    if (!s.snapshots.times.empty()) {
        const wave::SnapshotGrid sg = wave::make_snapshot_grid(s);
        const double pts = static_cast<double>(sg.x1.size() * sg.x3.size());
        bytes += 8.0 * velocities + pts * 2 * sizeof(wave::BilinearStencil) +
                 16.0 * pts * static_cast<double>(s.snapshots.times.size());
    }
    const double steps = 2.0 * s.time.end * s.material.c_max() * std::sqrt(2.0) / h + 2;
    bytes += 24.0 * steps * static_cast<double>(s.receivers.size()) /
             std::max(1, s.output.receiver_interval);
    return bytes;
}

std::int64_t block_steps_for(const Layout& g, bool track_fields, double cache_bytes) {
    const double row_bytes = 8.0 * static_cast<double>(g.n1 + 1) * (track_fields ? 7.0 : 5.0);
    const auto m = static_cast<std::int64_t>(cache_bytes / (4.0 * row_bytes));
    return std::clamp<std::int64_t>(m, 1, 16);
}

EfitSolver::EfitSolver(const wave::Scene& scene, const wave::RunContext& ctx, EfitOptions options)
    : scene_(scene), ctx_(ctx), opt_(options) {}

wave::BilinearStencil EfitSolver::sampler(const wave::RegularGrid& grid, double x1, double x3, bool odd,
                                          double& sign) const {
    sign = 1.0;
    if (!g_.mirror_x0) return face_stencil(grid, x1, x3);
    if (x1 < x0_) {
        x1 = 2.0 * x0_ - x1;
        if (odd) sign = -1.0;
    }
    wave::BilinearStencil s = face_stencil(grid, x1, x3);
    if (x1 < grid.origin1) {
        // Between the plane and the first v3 column: the even image of that column is half a cell
        // beyond the plane, so the bilinear value is the column's (weight f1 = 0, not extrapolated).
        s.weight = {s.weight[0] + s.weight[1], 0.0, s.weight[2] + s.weight[3], 0.0};
    }
    return s;
}

wave::StableDt EfitSolver::setup() {
    h_ = scene_.efit.spacing;
    x0_ = 0.0;
    mass_ = 1.0;
    g_.mirror_x0 = false;
    if (opt_.mirror_x1) {
        const double half = 0.5 * scene_.width;
        if (std::abs(scene_.source.center - half) > 1e-9 * scene_.width)
            throw wave::BadInput("--mirror-x1: source.center = " + fmt(scene_.source.center) +
                                 " m is not the middle of the plate (" + fmt(half) +
                                 " m), so the scene is not symmetric about x1 = W/2");
        g_.n1 = cells_along(half, h_, "domain.width / 2 (--mirror-x1)");
        g_.mirror_x0 = true;
        x0_ = half;
        mass_ = 2.0;
    } else {
        g_.n1 = cells_along(scene_.width, h_, "domain.width");
    }
    g_.n3 = cells_along(scene_.height, h_, "domain.height");
    const wave::Material& m = scene_.material;
    c_ = {m.C11, m.C13, m.C33, m.C55};
    rho_ = m.rho;

    stable_ = homogeneous_grid_stable_dt(c_, rho_, h_);

    auto sz = [](std::int64_t n) { return static_cast<std::size_t>(n); };
    t11_.assign(sz(g_.normal_size()), 0.0);
    t33_.assign(sz(g_.normal_size()), 0.0);
    t13_.assign(sz(g_.shear_size()), 0.0);
    v1_.assign(sz(g_.v1_size()), 0.0);
    v3_.assign(sz(g_.v3_size()), 0.0);
    track_fields_ = !scene_.snapshots.times.empty();
    if (track_fields_) {
        u1_.assign(v1_.size(), 0.0);
        u3_.assign(v3_.size(), 0.0);
    }

    // Source patch: the top-face v3 nodes ((i + 1/2) h, 0) on the patch, with their profile weight.
    profile_.clear();
    patch_begin_ = -1;
    for (std::int64_t i = 0; i < g_.n1; ++i) {
        const double x1 = x0_ + (static_cast<double>(i) + 0.5) * h_;
        if (!scene_.source.on_patch(x1)) continue;
        if (patch_begin_ < 0) patch_begin_ = i;
        profile_.push_back(scene_.source.profile_at(x1));
    }
    if (patch_begin_ < 0)
        throw wave::BadInput("source.width: the patch covers no top-face node at efit.spacing " +
                             fmt(h_) + " m");
    source_values_.assign(profile_.size(), 0.0);

    const wave::RegularGrid g1 = v1_grid(g_, h_, x0_), g3 = v3_grid(g_, h_, x0_);
    rec1_.clear();
    rec3_.clear();
    rec_sign1_.clear();
    double sign = 1.0, even = 1.0;
    for (const auto& r : scene_.receivers) {
        rec1_.push_back(sampler(g1, r.x1, r.x3, true, sign));
        rec3_.push_back(sampler(g3, r.x1, r.x3, false, even));
        rec_sign1_.push_back(sign);
    }
    rec_u1_.assign(scene_.receivers.size(), 0.0);
    rec_u3_.assign(scene_.receivers.size(), 0.0);
    // Temporal blocking's split row: near the middle, where no receiver stencil reads both
    // velocity row split - 1 and row split (those two rows are updated by different threads).
    auto row_of_v1 = [&](std::int64_t q) { return q / (g_.n1 + 1); };
    auto row_of_v3 = [&](std::int64_t q) { return q / g_.n1; };
    auto straddles = [&](std::int64_t h) {
        for (std::size_t r = 0; r < rec1_.size(); ++r)
            for (int c = 0; c < 2; ++c) {
                bool above = false, below = false;
                for (std::int64_t q : (c == 0 ? rec1_[r] : rec3_[r]).index) {
                    const std::int64_t row = c == 0 ? row_of_v1(q) : row_of_v3(q);
                    above = above || row < h;
                    below = below || row >= h;
                }
                if (above && below) return true;
            }
        return false;
    };
    split_ = g_.n3 / 2;
    while (split_ <= g_.n3 - 2 && straddles(split_)) ++split_;
    block_ = opt_.time_block > 0 ? opt_.time_block : block_steps_for(g_, track_fields_);
    row_sums_.assign(static_cast<std::size_t>(row_sums_size(g_)), 0.0);
    const auto nb = static_cast<std::size_t>(block_), nr = scene_.receivers.size();
    block_source_.assign(nb * profile_.size(), 0.0);
    block_steps_.assign(nb, BlockStep{});
    block_sums_.assign(nb, StepSums{});
    block_row_sums_.assign(nb * static_cast<std::size_t>(row_sums_size(g_)), 0.0);
    pending_.assign(nb * nr * 2, Pending{});
    block_u1_.assign(nb * nr, 0.0);
    block_u3_.assign(nb * nr, 0.0);

    energy_interval_ = std::max(1, scene_.output.energy_interval);
    if (track_fields_) {
        const wave::SnapshotGrid sg = wave::make_snapshot_grid(scene_);
        snap1_.clear();
        snap3_.clear();
        snap_sign1_.clear();
        for (double x3 : sg.x3)
            for (double x1 : sg.x1) {
                snap1_.push_back(sampler(g1, x1, x3, true, sign));
                snap3_.push_back(sampler(g3, x1, x3, false, even));
                snap_sign1_.push_back(sign);
            }
    }
    return stable_;
}

void EfitSolver::start(const wave::TimePlan& plan) {
    plan_ = plan;
    step_ = 0;
    strain_sum_ = 0.0;
    snapshots_taken_ = 0;
}

TopBoundary EfitSolver::top_boundary(double t_n, double dt, std::span<double> values) const {
    const wave::TimeFunction& f = scene_.source.time_function;
    if (scene_.source.kind == wave::SourceKind::traction) {
        // sigma33 = -p(t_n) on the patch, at the stress time level of this velocity update.
        const double p = f.value(t_n);
        for (std::size_t j = 0; j < profile_.size(); ++j) values[j] = -p * profile_[j];
    } else {
        // Hard source: v3 = s'(t_{n+1/2}) on the patch (velocities live at half steps).
        const double sd = f.derivative(t_n + 0.5 * dt);
        for (std::size_t j = 0; j < profile_.size(); ++j) values[j] = sd * profile_[j];
    }
    TopBoundary top;
    top.begin = patch_begin_;
    if (scene_.source.kind == wave::SourceKind::traction)
        top.sigma33 = values;
    else
        top.hard_v3 = values;
    return top;
}

bool EfitSolver::step_energy(std::int64_t n, const StepSums& sums, wave::StepEnergy& energy) {
    const bool energy_now = n % energy_interval_ == 0;
    if (energy_now) {
        // Energy at t_n: the leap-frog invariant (1/2) v^{n-1/2} M v^{n+1/2} + (1/2) T^n C^-1 T^n;
        // the monitor's norm (1/2)|v^{n+1/2}|_M^2 + the strain energy is positive.
        const double area = mass_ * h_ * h_;  // the whole body's: twice the half's with mirror_x1
        energy.kinetic = 0.5 * rho_ * area * sums.velocity.old_dot_new;
        energy.strain = 0.5 * area * strain_sum_;
        energy.norm = 0.5 * rho_ * area * sums.velocity.new_sq + 0.5 * area * strain_sum_;
    }
    if ((n + 1) % energy_interval_ == 0) strain_sum_ = sums.strain;
    return energy_now;
}

bool EfitSolver::advance(double dt, wave::StepEnergy& energy) {
    const std::int64_t n = step_;
    const double t_n = static_cast<double>(n) * dt;
    const TopBoundary top = top_boundary(t_n, dt, source_values_);
    const bool energy_now = n % energy_interval_ == 0;
    const bool strain_next = (n + 1) % energy_interval_ == 0;
    // Velocities to v^{n+1/2}, then stresses to T^{n+1}, in one fused sweep.
    const StepSums sums = leapfrog_step(g_, c_, dt / h_, dt / (rho_ * h_), top, t11_, t33_, t13_,
                                        v1_, v3_, energy_now, strain_next, row_sums_);
    const bool have = step_energy(n, sums, energy);

    // Displacement u^{n+1} = u^n + dt v^{n+1/2}: at the integer steps, like the stresses.
    for (std::size_t r = 0; r < rec1_.size(); ++r) {
        rec_u1_[r] += dt * (rec_sign1_[r] * rec1_[r].apply(v1_));
        rec_u3_[r] += dt * rec3_[r].apply(v3_);
    }
    if (track_fields_) {
        accumulate(dt, v1_, u1_);
        accumulate(dt, v3_, u3_);
    }
    step_ = n + 1;
    return have;
}

std::int64_t EfitSolver::block_steps() const { return block_; }

void EfitSolver::on_row(void* self, std::int64_t s, std::int64_t k) {
    auto& me = *static_cast<EfitSolver*>(self);
    const double dt = me.block_dt_;
    const std::int64_t n1 = me.g_.n1;
    if (me.track_fields_) {
        if (k < me.g_.n3) accumulate_rows(dt, me.v1_, me.u1_, k * (n1 + 1), n1 + 1);
        accumulate_rows(dt, me.v3_, me.u3_, k * n1, n1);
    }
    const std::size_t nr = me.rec1_.size(), base = static_cast<std::size_t>(s) * nr;
    for (std::size_t r = 0; r < nr; ++r) {
        for (int c = 0; c < 2; ++c) {
            const wave::BilinearStencil& st = c == 0 ? me.rec1_[r] : me.rec3_[r];
            const std::vector<double>& field = c == 0 ? me.v1_ : me.v3_;
            const std::int64_t stride = c == 0 ? n1 + 1 : n1;
            Pending& pd = me.pending_[(base + r) * 2 + static_cast<std::size_t>(c)];
            // Only the thread that updates a stencil's rows touches its entry: a call for a row the
            // stencil does not read must not even look at it (the other region's thread may).
            bool mine = false;
            for (int q = 0; q < 4; ++q)
                if (st.index[static_cast<std::size_t>(q)] / stride == k) {
                    pd.value[q] = field[static_cast<std::size_t>(st.index[static_cast<std::size_t>(q)])];
                    ++pd.count;
                    mine = true;
                }
            if (!mine || pd.count != 4) continue;
            // apply()'s arithmetic on the gathered values, then advance()'s update.
            const auto& w = st.weight;
            const double v = w[0] * pd.value[0] + w[1] * pd.value[1] + w[2] * pd.value[2] + w[3] * pd.value[3];
            pd = Pending{};
            if (c == 0) {
                me.rec_u1_[r] += dt * (me.rec_sign1_[r] * v);
                me.block_u1_[base + r] = me.rec_u1_[r];
            } else {
                me.rec_u3_[r] += dt * v;
                me.block_u3_[base + r] = me.rec_u3_[r];
            }
        }
    }
}

void EfitSolver::advance_block(double dt, std::int64_t m, std::span<wave::StepEnergy> energy,
                               std::span<std::uint8_t> have, std::span<double> u1, std::span<double> u3) {
    if (m == 1) {
        // One step (--time-block 1, or a block cut to one step): the single fused step.
        have[0] = advance(dt, energy[0]) ? 1 : 0;
        return;
    }
    const std::size_t np = profile_.size(), nm = static_cast<std::size_t>(m);
    for (std::size_t i = 0; i < nm; ++i) {
        const std::int64_t n = step_ + static_cast<std::int64_t>(i);
        const std::span<double> values = std::span(block_source_).subspan(i * np, np);
        BlockStep& st = block_steps_[i];
        st.top = top_boundary(static_cast<double>(n) * dt, dt, values);
        st.want_sums = n % energy_interval_ == 0;
        st.want_energy = (n + 1) % energy_interval_ == 0;
    }
    block_dt_ = dt;
    leapfrog_block(g_, c_, dt / h_, dt / (rho_ * h_), std::span(block_steps_).first(nm), t11_, t33_, t13_, v1_,
                   v3_, RowHook{&EfitSolver::on_row, this}, block_row_sums_, block_sums_, split_);
    for (std::size_t i = 0; i < nm; ++i)
        have[i] = step_energy(step_ + static_cast<std::int64_t>(i), block_sums_[i], energy[i]) ? 1 : 0;
    const std::size_t nr = rec1_.size();
    std::copy_n(block_u1_.begin(), (nm - 1) * nr, u1.begin());
    std::copy_n(block_u3_.begin(), (nm - 1) * nr, u3.begin());
    step_ += m;
}

void EfitSolver::sample_receivers(std::span<double> u1, std::span<double> u3) {
    for (std::size_t r = 0; r < u1.size(); ++r) {
        u1[r] = rec_u1_[r];
        u3[r] = rec_u3_[r];
    }
}

void EfitSolver::sample_snapshot(std::span<double> u1, std::span<double> u3) {
    const auto np = static_cast<std::int64_t>(snap1_.size());
#pragma omp parallel for schedule(static)
    for (std::int64_t p = 0; p < np; ++p) {
        const auto q = static_cast<std::size_t>(p);
        u1[q] = snap_sign1_[q] * snap1_[q].apply(u1_);
        u3[q] = snap3_[q].apply(u3_);
    }
    // The displacement fields are integrated only while snapshots are pending.
    if (++snapshots_taken_ == plan_.snapshot_steps.size()) track_fields_ = false;
}

void EfitSolver::save_state(wave::StateWriter& w) const {
    w.f64("efit.t11", t11_);
    w.f64("efit.t33", t33_);
    w.f64("efit.t13", t13_);
    w.f64("efit.v1", v1_);
    w.f64("efit.v3", v3_);
    w.i64("efit.track_fields", track_fields_ ? 1 : 0);
    if (track_fields_) {
        w.f64("efit.u1", u1_);
        w.f64("efit.u3", u3_);
    }
    w.f64("efit.rec_u1", rec_u1_);
    w.f64("efit.rec_u3", rec_u3_);
    w.i64("efit.step", step_);
    w.f64("efit.strain_sum", strain_sum_);
    w.i64("efit.snapshots_taken", static_cast<std::int64_t>(snapshots_taken_));
}

void EfitSolver::load_state(const wave::StateReader& r) {
    r.f64_into("efit.t11", t11_);
    r.f64_into("efit.t33", t33_);
    r.f64_into("efit.t13", t13_);
    r.f64_into("efit.v1", v1_);
    r.f64_into("efit.v3", v3_);
    track_fields_ = r.i64_scalar("efit.track_fields") != 0;
    if (track_fields_) {
        r.f64_into("efit.u1", u1_);
        r.f64_into("efit.u3", u3_);
    }
    r.f64_into("efit.rec_u1", rec_u1_);
    r.f64_into("efit.rec_u3", rec_u3_);
    step_ = r.i64_scalar("efit.step");
    strain_sum_ = r.f64_scalar("efit.strain_sum");
    snapshots_taken_ = static_cast<std::size_t>(r.i64_scalar("efit.snapshots_taken"));
}

std::int64_t EfitSolver::n_unknowns() const {
    return 2 * g_.normal_size() + (g_.n1 - 1) * (g_.n3 - 1) + g_.v1_size() + g_.v3_size();
}

wave::Results EfitSolver::run() {
    const FlushSubnormals flush;
    return wave::run_time_loop(*this, scene_, ctx_, "efit");
}

void EfitSolver::add_attributes(wave::Results& r, const wave::LoopTiming&) const {
    r.set("cells_x1", g_.n1);
    r.set("cells_x3", g_.n3);
    r.set("source_nodes", static_cast<std::int64_t>(profile_.size()));
    r.set("free_faces", std::string("half-cell velocity nodes, zero T13 on faces (vacuum/image rule)"));
    r.set("energy_kinetic_form", std::string("(1/2) v^{n-1/2} . M v^{n+1/2} (leap-frog invariant)"));
    r.set("receiver_interpolation",
          std::string("bilinear on each staggered grid, linear extrapolation to faces"));
    r.set("symmetry", std::string(g_.mirror_x0 ? "mirror_x1: the half x1 >= W/2 computed, mirror plane at W/2"
                                               : "none: the whole plate computed"));
    r.set("time_block", block_);
}

wave::Results run_efit(const wave::Scene& scene, const wave::RunContext& ctx, EfitOptions options) {
    EfitSolver solver(scene, ctx, options);
    return solver.run();
}

}  // namespace efit
