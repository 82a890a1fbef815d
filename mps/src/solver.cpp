#include "mps/solver.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

#include "mps/patch_edge.hpp"
#include "wave/sampling.hpp"

namespace wave::mps {

namespace {
std::int64_t particles_along(double length, double l0, const char* key) {
    const double n = length / l0;
    const auto k = static_cast<std::int64_t>(std::llround(n));
    if (k < 2 || std::abs(n - static_cast<double>(k)) > 1e-6 * n)
        throw BadInput(std::string("mps.spacing: does not divide the domain's ") + key);
    return k;
}
}  // namespace

ModelSettings settings_from_scene(const Scene& scene) {
    ModelSettings s;
    s.l0 = scene.mps.spacing;
    s.boundary = parse_boundary(scene.mps.boundary);
    s.n1 = lattice_count(s.boundary, particles_along(scene.width, s.l0, "width"));
    s.n3 = lattice_count(s.boundary, particles_along(scene.height, s.l0, "height"));
    s.re_over_l0 = scene.mps.re_over_l0;
    s.jitter = scene.mps.jitter;
    s.seed = static_cast<std::uint64_t>(scene.mps.seed);
    s.n0_interior = scene.mps.n0 == "interior";
    s.rotation = parse_rotation(scene.mps.rotation);
    s.kinematics = parse_kinematics(scene.mps.kinematics);
    s.material = scene.material;
    s.variant = parse_variant(scene.mps.variant);
    if (s.boundary == Boundary::face && s.variant == Variant::seed)
        throw BadInput("mps.boundary: \"face\" needs mps.variant = corrected, lsmps or drp (the seed keeps its cell "
                       "lattice)");
    const std::string& nb = scene.mps.neighbours;
    if (nb == "stencil" && s.jitter > 0.0)
        throw BadInput("mps.neighbours: \"stencil\" needs mps.jitter = 0 (jitter forces the list)");
    s.path = (nb == "list" || (nb == "auto" && s.jitter > 0.0)) ? NeighbourPath::list
                                                                 : NeighbourPath::stencil;
    s.stabilisation = parse_stabilisation(scene.mps.stabilisation);
    if (s.stabilisation == Stabilisation::axis && s.variant != Variant::drp)
        throw BadInput("mps.stabilisation: \"axis\" needs mps.variant = drp (its stencil has no diagonal pairs)");
    if (s.variant != Variant::seed) {
        // The variational variants (mps/README.md "Variants") have no rotation pass and no n0:
        // refuse the seed's options rather than ignore them.
        const std::string v = std::string("\"") + to_string(s.variant) + "\"";
        if (s.path != NeighbourPath::stencil)
            throw BadInput("mps.variant: " + v + " runs on the stencil path only (mps.jitter = 0, mps.neighbours = auto or stencil)");
        if (scene.mps.rotation != "polar")
            throw BadInput("mps.rotation: the " + v + " variant has no rotation pass (its strain is sym G or Green-Lagrange: mps.kinematics); leave it at polar");
        if (scene.mps.n0 != "mean")
            throw BadInput("mps.n0: the " + v + " variant has no n0 (its operators are normalised per particle); leave it at mean");
        if (s.variant == Variant::drp && std::abs(s.re_over_l0 - 2.1) > 1e-12)
            throw BadInput("mps.re_over_l0: the \"drp\" variant has its own fixed stencil; leave re_over_l0 at 2.1");
    }
    return s;
}

StableDtResult stable_dt(const ModelSettings& full, std::int64_t cap, double edge_spring_over_c33) {
    ModelSettings s = full;
    if (cap > 0) s.n1 = std::min(s.n1, cap), s.n3 = std::min(s.n3, cap);
    Operator op(s);
    const auto n = static_cast<std::size_t>(op.size());
    const std::int64_t sprung = s.n1 / 2;  // top row, middle
    double g = 0.0;
    if (edge_spring_over_c33 > 0.0) {
        g = edge_spring_over_c33 * s.material.C33 / (s.material.rho * op.volumes().volume(sprung) * s.l0 * s.l0);
    }
    std::vector<double> u(2 * n), a(2 * n);
    // Amplitude of the probe displacement: 1e-6 l0 keeps the geometric non-linearity of the
    // rotation (relative O(theta)) far below the estimate's tolerance.
    const double amp = 1e-6 * s.l0;
    auto apply = [&](std::span<const double> x, std::span<double> y) {
        double xmax = 0.0;
        for (double v : x) xmax = std::max(xmax, std::abs(v));
        const double eps = amp / xmax;
        for (std::size_t i = 0; i < 2 * n; ++i) u[i] = eps * x[i];
        op.acceleration(std::span(u).first(n), std::span(u).last(n), std::span(a).first(n),
                        std::span(a).last(n));
        for (std::size_t i = 0; i < 2 * n; ++i) y[i] = -a[i] / eps;
        if (g > 0.0) y[n + static_cast<std::size_t>(sprung)] += g * x[n + static_cast<std::size_t>(sprung)];
    };
    PowerIterationOptions o;
    o.max_iterations = 4000;
    // Start near the grid-scale checkerboard k = (pi, pi)/l0, where the interior symbol peaks
    // (test_mps_dispersion), plus a random part so that no mode is missed: fewer iterations.
    o.start.resize(2 * n);
    {
        std::mt19937_64 rng(12345);
        std::uniform_real_distribution<double> r(-0.1, 0.1);
        for (std::size_t p = 0; p < n; ++p) {
            const auto i = static_cast<std::int64_t>(p) % s.n1, k = static_cast<std::int64_t>(p) / s.n1;
            const double c = ((i + k) % 2 == 0) ? 1.0 : -1.0;
            o.start[p] = c + r(rng);
            o.start[n + p] = c + r(rng);
        }
    }
    return {estimate_stable_dt(2 * n, apply, o), s.n1, s.n3};
}

Solver::Solver(const Scene& scene, const RunContext& ctx, SolverOptions opt) : scene_(scene), ctx_(ctx), opt_(opt) {}

Results Solver::run() { return run_time_loop(*this, scene_, ctx_, "mps"); }

StableDt Solver::setup() {
    ms_ = settings_from_scene(scene_);
    if (opt_.source_at_face && ms_.variant == Variant::seed)
        throw BadInput("--source-at-face: only with mps.variant = corrected, lsmps or drp (the seed keeps its source row)");
    if (opt_.source_at_face && (scene_.source.kind != SourceKind::displacement || ms_.n3 < 2))
        throw BadInput("--source-at-face: needs a displacement source and at least two particle rows");
    if (opt_.source_at_face && ms_.boundary == Boundary::face)
        throw BadInput("--source-at-face: with mps.boundary = face the source row is the face already");
    op_ = std::make_unique<Operator>(ms_);
    const auto n = static_cast<std::size_t>(op_->size());
    u1_.assign(n, 0.0), u3_.assign(n, 0.0), v1_.assign(n, 0.0), v3_.assign(n, 0.0);
    a1_.assign(n, 0.0), a3_.assign(n, 0.0), un1_.assign(n, 0.0), un3_.assign(n, 0.0);

    // Source particles: the top row's particles whose centre lies on the patch; with the patch-edge
    // springs (mps/patch_edge.hpp: a variant's uniform displacement patch), those the edge rule
    // prescribes, and the springs next to the edges.
    const FaceVolumes& fv = op_->volumes();
    const std::string& pe = scene_.mps.patch_edge;
    if (pe == "spring" && ms_.variant == Variant::seed)
        throw BadInput("mps.patch_edge: \"spring\" needs mps.variant = corrected, lsmps or drp (the seed keeps its prescribed patch)");
    if (pe == "spring" && opt_.source_at_face)
        throw BadInput("mps.patch_edge: \"spring\" and --source-at-face exclude each other; give --patch-edge prescribed");
    if (pe == "spring" && !(scene_.source.kind == SourceKind::displacement && scene_.source.profile == SourceProfile::uniform))
        throw BadInput("mps.patch_edge: \"spring\" needs a displacement source with the uniform profile (a hann patch has no edge)");
    const bool springs = !opt_.source_at_face && scene_.source.kind == SourceKind::displacement &&
                         scene_.source.profile == SourceProfile::uniform &&
                         (pe == "spring" || (pe == "auto" && ms_.variant != Variant::seed));
    if (springs) patch_edge_ = "spring";
    const double half = 0.5 * scene_.source.width;
    std::vector<std::pair<std::int64_t, double>> sprung;  // particle, edge fraction
    for (std::int64_t i = 0; i < ms_.n1; ++i) {
        const double x = op_->x1()[i];
        if (!springs) {
            if (scene_.source.on_patch(x)) source_index_.push_back(i), source_profile_.push_back(scene_.source.profile_at(x));
            continue;
        }
        const PatchEdgeRole role = patch_edge_role(x, scene_.source.center, half, ms_.l0);
        if (role.kind == PatchEdgeRole::prescribed) source_index_.push_back(i), source_profile_.push_back(1.0);
        else if (role.kind == PatchEdgeRole::spring) sprung.emplace_back(i, role.fraction);
    }
    // The calibration only where a particle needs a spring (none where the edges fall half-way
    // between particles: the cell lattice at the seed plates' spacings).
    if (!sprung.empty()) edge_calibration_ = calibrate_patch_edge(ms_);
    for (const auto& [i, e] : sprung) {
        const double k = spring_over_c33(edge_calibration_.k0_over_c33, e);
        edge_spring_max_ = std::max(edge_spring_max_, k);
        // Prescribed, the particle would put its edge l0 (1 - e) further out.
        edge_width_l0_ += 1.0 - e;
        spring_index_.push_back(i);
        spring_rate_.push_back(k * scene_.material.C33 / (scene_.material.rho * fv.volume(i) * ms_.l0 * ms_.l0));
    }
    if (source_index_.empty()) throw BadInput("source.width: no particle centre lies on the patch");
    if (ms_.boundary == Boundary::face) {
        // The traction's force on a face particle: p times the length of the patch it stands for
        // ([x - l0/2, x + l0/2] within the patch and the plate: l0/2 at a patch edge on a particle),
        // on its mass rho v l0^2; as the multiplier of the cell lattice's p / (rho l0).
        const double l0 = ms_.l0, c = scene_.source.center;
        for (const std::int64_t p : source_index_) {
            const double x = op_->x1()[p];
            const double lo = std::max({x - 0.5 * l0, c - half, 0.0}), hi = std::min({x + 0.5 * l0, c + half, scene_.width});
            traction_weight_.push_back(std::max(0.0, hi - lo) / (fv.volume(p) * l0));
        }
    }
    old_v1_.assign(fv.index.size(), 0.0), old_v3_.assign(fv.index.size(), 0.0);

    std::vector<double> rx1, rx3;
    for (const auto& r : scene_.receivers) rx1.push_back(r.x1), rx3.push_back(r.x3);
    receivers_ = make_interpolator(*op_, rx1, rx3);
    if (!scene_.snapshots.times.empty()) {
        const SnapshotGrid grid = make_snapshot_grid(scene_);
        std::vector<double> sx1, sx3;
        for (double z : grid.x3)
            for (double x : grid.x1) sx1.push_back(x), sx3.push_back(z);
        snapshot_points_ = make_interpolator(*op_, sx1, sx3);
    }

    // A jittered set is its own random sample: its limit is taken on the whole set.
    sdt_ = stable_dt(ms_, ms_.jitter > 0.0 ? 0 : 96, edge_spring_max_);
    return sdt_.dt;
}

void Solver::start(const TimePlan&) { step_ = 0; }

void Solver::impose_source(double t) {
    if (scene_.source.kind != SourceKind::displacement) return;
    const TimeFunction& f = scene_.source.time_function;
    const double s = f.value(t), ds = f.derivative(t);
    if (opt_.source_at_face) {
        // At the face x3 = 0, not at the particle row l0/2 below it (an O(l0) offset of the wave's
        // origin): the linear extrapolation of rows 0 and 1 to the face, 3/2 u_0 - 1/2 u_1 = s(t).
        const std::int64_t n1 = ms_.n1;
        for (std::size_t e = 0; e < source_index_.size(); ++e) {
            const std::int64_t p = source_index_[e];
            u3_[p] = (s * source_profile_[e] + 0.5 * u3_[p + n1]) / 1.5;
            v3_[p] = (ds * source_profile_[e] + 0.5 * v3_[p + n1]) / 1.5;
        }
        return;
    }
    for (std::size_t e = 0; e < source_index_.size(); ++e) {
        u3_[source_index_[e]] = s * source_profile_[e];  // r3 = r3^0 + s(t) profile (S15)
        v3_[source_index_[e]] = ds * source_profile_[e];
    }
}

void Solver::before_update(std::span<double> a1, std::span<double> a3) {
    const double t = step_t_;
    if (!spring_index_.empty()) {
        // The patch-edge springs: k (s(t_n) - u3^n) on a(u^n), a conservative force (a potential
        // 1/2 k (u3 - s)^2 moving with the source).
        const double sv = scene_.source.time_function.value(t);
        for (std::size_t e = 0; e < spring_index_.size(); ++e) {
            const auto p = static_cast<std::size_t>(spring_index_[e]);
            a3[p] += spring_rate_[e] * (sv - u3_[p]);
        }
    }
    if (scene_.source.kind == SourceKind::traction) {
        // sigma33 = -p on the patch of the face x3 = 0 (outward normal -e3): the traction on the
        // body is +p e3, a force p l0 per unit thickness on each patch particle of mass rho l0^2.
        const double g = scene_.source.time_function.value(t) / (scene_.material.rho * ms_.l0);
        if (traction_weight_.empty())
            for (std::size_t e = 0; e < source_index_.size(); ++e) a3[source_index_[e]] += g * source_profile_[e];
        else
            for (std::size_t e = 0; e < source_index_.size(); ++e)
                a3[source_index_[e]] += g * source_profile_[e] * traction_weight_[e];
    }
    // The face lattice's masses rho v_i l0^2: the step's sums count every particle with v = 1, so
    // the particles with v < 1 give back their deficit (of u.a now, of v_old.v_new after the update).
    const FaceVolumes& fv = op_->volumes();
    d_ua_ = 0.0;
    for (std::size_t e = 0; e < fv.index.size(); ++e) {
        const std::int64_t p = fv.index[e];
        d_ua_ += fv.deficit[e] * (u1_[p] * a1[p] + u3_[p] * a3[p]);
        old_v1_[e] = v1_[p], old_v3_[e] = v3_[p];
    }
}

bool Solver::advance(double dt, StepEnergy& energy) {
    const double t = static_cast<double>(step_) * dt;
    // a(u^n), the hook (source, bookkeeping; before_update), the update into u^{n+1}: fused into
    // the operator's passes where the variant has them (kernels.hpp "Fused passes"). The source
    // particles and the face particles lie in the band the fused passes leave to the hook.
    step_t_ = t;
    const UpdateSums sums = op_->step(dt, u1_, u3_, v1_, v3_, un1_, un3_, a1_, a3_, this);
    u1_.swap(un1_), u3_.swap(un3_);
    const FaceVolumes& fv = op_->volumes();
    const double d_ua = d_ua_;
    double d_v2 = 0.0;
    for (std::size_t e = 0; e < fv.index.size(); ++e) {
        const std::int64_t p = fv.index[e];
        d_v2 += fv.deficit[e] * (old_v1_[e] * v1_[p] + old_v3_[e] * v3_[p]);
    }
    impose_source(t + dt);
    ++step_;
    // Energy of level n: kinetic 1/2 m v^{n-1/2} . v^{n+1/2} (the velocities on either side of
    // t_n) and strain -1/2 m u^n . a(u^n), the quadratic form of the linearised operator: the
    // leap-frog's conserved energy for a symmetric operator.
    const double mass = scene_.material.rho * ms_.l0 * ms_.l0;
    energy.kinetic = 0.5 * mass * (sums.v2 - d_v2);
    energy.strain = -0.5 * mass * (sums.ua - d_ua);
    energy.norm = energy.kinetic + std::abs(energy.strain);
    return true;
}

void Solver::save_state(StateWriter& w) const {
    w.f64("mps.u1", u1_);
    w.f64("mps.u3", u3_);
    w.f64("mps.v1", v1_);
    w.f64("mps.v3", v3_);
    w.i64("mps.step", step_);
}

void Solver::load_state(const StateReader& r) {
    r.f64_into("mps.u1", u1_);
    r.f64_into("mps.u3", u3_);
    r.f64_into("mps.v1", v1_);
    r.f64_into("mps.v3", v3_);
    step_ = r.i64_scalar("mps.step");
}

void Solver::sample_receivers(std::span<double> u1, std::span<double> u3) {
    for (std::size_t k = 0; k < u1.size(); ++k) {
        u1[k] = receivers_.apply(k, u1_);
        u3[k] = receivers_.apply(k, u3_);
    }
}

void Solver::sample_snapshot(std::span<double> u1, std::span<double> u3) {
    const std::size_t m = snapshot_points_.points();
#pragma omp parallel for schedule(static)
    for (std::size_t q = 0; q < m; ++q) {
        u1[q] = snapshot_points_.apply(q, u1_);
        u3[q] = snapshot_points_.apply(q, u3_);
    }
}

void Solver::add_attributes(Results& r, const LoopTiming& timing) const {
    r.set("stable_dt_lattice", std::to_string(sdt_.n1) + "x" + std::to_string(sdt_.n3));
    r.set("n_particles", op_->size());
    r.set("n1", ms_.n1);
    r.set("n3", ms_.n3);
    r.set("n_pairs", op_->n_pairs());
    r.set("re_over_l0", ms_.re_over_l0);
    r.set("n0", op_->n0());
    r.set("n0_kind", ms_.n0_interior ? std::string("interior") : std::string("mean"));
    r.set("n0_mean", op_->n0_mean_value());
    r.set("n0_interior", op_->n0_interior_value());
    r.set("rotation", std::string(to_string(ms_.rotation)));
    r.set("kinematics", std::string(to_string(ms_.kinematics)));
    r.set("neighbours", std::string(ms_.path == NeighbourPath::stencil ? "stencil" : "list"));
    r.set("jitter", ms_.jitter);
    r.set("seed", static_cast<std::int64_t>(ms_.seed));
    r.set("variant", scene_.mps.variant);
    r.set("boundary", std::string(to_string(ms_.boundary)));
    if (op_->is_variational()) {
        r.set("variant_kappa", variant_kappa(ms_));
        r.set("operator", std::string("variational: least-squares gradient (V1), ") +
                              (ms_.kinematics == Kinematics::green_lagrange ? "Green-Lagrange/PK1 stress (V2), "
                                                                             : "small-strain stress C : sym G (V2 linearised), ") +
                              std::string("residual stabilisation kappa (V3-V5); no rotation pass, no n0" +
                                      std::string(ms_.variant == Variant::lsmps ? "; fit of order 2 (L1-L2)" : "")));
        if (ms_.variant == Variant::drp) {
            r.set("drp_w2", ms_.drp_w2);
            const AxisModuli am = axis_moduli(ms_);
            r.set("stabilisation", std::string(to_string(ms_.stabilisation)));
            // kappa per component C along axis A (Pa), kappa_CA
            r.set("stabilisation_kappa_11", am.k11), r.set("stabilisation_kappa_13", am.k13);
            r.set("stabilisation_kappa_31", am.k31), r.set("stabilisation_kappa_33", am.k33);
        }
    }
    r.set("source_particles", static_cast<std::int64_t>(source_index_.size()));
    r.set("patch_edge", patch_edge_);
    if (patch_edge_ == "spring") r.set("patch_edge_springs", static_cast<std::int64_t>(spring_index_.size()));
    if (!spring_index_.empty()) {
        r.set("patch_edge_k0_over_c33", edge_calibration_.k0_over_c33);
        r.set("patch_edge_spring_max_over_c33", edge_spring_max_);
        r.set("patch_edge_width_l0", edge_width_l0_);
        r.set("patch_edge_calibration",
              "model " + std::to_string(edge_calibration_.n1) + " x " + std::to_string(edge_calibration_.n3) + ", " +
                  std::to_string(edge_calibration_.steps) + " steps; trial springs " +
                  std::to_string(edge_calibration_.trial_over_c33[0]) + ", " + std::to_string(edge_calibration_.trial_over_c33[1]) +
                  " C33: edge fractions " + std::to_string(edge_calibration_.trial_fraction[0]) + ", " +
                  std::to_string(edge_calibration_.trial_fraction[1]));
    }
    r.set("source_position",
          std::string(ms_.boundary == Boundary::face ? "face x3 = 0 (the face lattice's top row)"
                      : opt_.source_at_face          ? "face x3 = 0 (rows 0, 1 extrapolated linearly)"
                                                     : "top particle row (x3 = l0/2)"));
    r.set("receiver_interpolation", std::string(ms_.jitter == 0.0 ? "bilinear" : "weighted_least_squares"));
    r.set("energy_measure",
          std::string("kinetic 1/2 m v(t_n - dt/2).v(t_n + dt/2); strain -1/2 m u.a(u) (linearised operator)"));
    r.set("particle_steps_per_s", timing.stepping_s > 0.0 ? static_cast<double>(op_->size()) *
                                                                 static_cast<double>(timing.n_steps) / timing.stepping_s
                                                           : 0.0);
}

}  // namespace wave::mps
