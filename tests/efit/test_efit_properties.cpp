// Properties of whole EFIT runs that need no stored data: mirror symmetry of the symmetric
// scene, and energy conservation once the source has stopped working.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <omp.h>

#include "../tiers.hpp"
#include "efit_test_util.hpp"

namespace {

namespace tiers = wave::tiers;
using namespace efit::testing;

// Energy after the pulse, no work done: the acceptance bounds of a conserving scheme, 0.1 % range
// and 0.01 % trend over the run; the leap-frog invariant itself is exact, and what 10 000 steps of
// round-off accumulate stays below round_off_over_10k_steps.
constexpr double energy_range_criterion = 1e-3;
constexpr double energy_trend_criterion = 1e-4;
constexpr double round_off_over_10k_steps = 1e-10;
// The kinetic part must swing by at least this fraction of E (the test is not trivially constant).
constexpr double kinetic_exchange_min = 0.05;

// Tier: kernel identity (tiers::kernel). The steel plate is symmetric about x1 = 50 mm and the grid
// mirrors onto itself, so u1 is odd and u3 even about the axis: at mirror receiver pairs (inside,
// near a corner, on the top face) and over the whole snapshot grid, relative to max |u|.
TEST(EfitProperties, SteelPlateIsMirrorSymmetric) {
    for (const char* kind : {"displacement", "traction"}) {
        wave::Scene s = wave::parse_scene_file(scene_file("test/efit_symmetry.toml"));
        if (std::string(kind) == "traction") {
            s.source.kind = wave::SourceKind::traction;
            s.source.time_function.amplitude = 1e6;
        }
        const wave::Results r = run_scene(s);
        double worst = 0.0;
        for (const auto& [a, b] : {std::pair{"L1", "R1"}, {"L2", "R2"}, {"L3", "R3"}}) {
            const auto& l = trace(r, a);
            const auto& m = trace(r, b);
            ASSERT_EQ(l.t.size(), m.t.size());
            double scale = 0.0, odd = 0.0, even = 0.0;
            for (std::size_t i = 0; i < l.t.size(); ++i) {
                scale = std::max({scale, std::abs(l.u1[i]), std::abs(l.u3[i])});
                odd = std::max(odd, std::abs(l.u1[i] + m.u1[i]));
                even = std::max(even, std::abs(l.u3[i] - m.u3[i]));
            }
            ASSERT_GT(scale, 0.0);
            worst = std::max({worst, odd / scale, even / scale});
            EXPECT_LT(odd / scale, tiers::kernel) << kind << " " << a;
            EXPECT_LT(even / scale, tiers::kernel) << kind << " " << a;
        }
        const std::size_t n1 = r.snapshot_x1.size(), n3 = r.snapshot_x3.size();
        ASSERT_EQ(r.snapshots.size(), 2u);
        for (const auto& snap : r.snapshots) {
            double scale = 0.0, err = 0.0;
            for (std::size_t k = 0; k < n3; ++k)
                for (std::size_t i = 0; i < n1; ++i) {
                    const std::size_t p = k * n1 + i, q = k * n1 + (n1 - 1 - i);
                    scale = std::max({scale, std::abs(snap.u1[p]), std::abs(snap.u3[p])});
                    err = std::max({err, std::abs(snap.u1[p] + snap.u1[q]), std::abs(snap.u3[p] - snap.u3[q])});
                }
            ASSERT_GT(scale, 0.0);
            worst = std::max(worst, err / scale);
            EXPECT_LT(err / scale, tiers::kernel) << kind << " snapshot t = " << snap.t;
        }
        std::printf("%s source: worst mirror asymmetry %.3g (relative to max |u|)\n", kind, worst);
    }
}

// Tier: kernel identity (tiers::kernel). --mirror-x1 computes only x1 >= W/2 with a mirror plane at W/2;
// every node of the half is updated as in the whole plate, so the receivers (both sides, read
// through the mirror on the left), the snapshots and the energy equal the whole plate's up to
// round-off in the sampling weights (the node coordinates are offset by W/2). And a scene whose
// source is off the middle is refused, naming the key.
TEST(EfitProperties, MirrorHalfEqualsWholePlate) {
    for (const char* kind : {"displacement", "traction"}) {
        wave::Scene s = wave::parse_scene_file(scene_file("test/efit_symmetry.toml"));
        s.output.energy = true;
        if (std::string(kind) == "traction") {
            s.source.kind = wave::SourceKind::traction;
            s.source.time_function.amplitude = 1e6;
        }
        wave::RunContext ctx;
        ctx.quiet = true;
        const wave::Results whole = efit::run_efit(s, ctx);
        const wave::Results half = efit::run_efit(s, ctx, efit::EfitOptions{true});
        EXPECT_EQ(attribute(half, "cells_x1") * 2, attribute(whole, "cells_x1"));
        ASSERT_EQ(attribute(half, "dt"), attribute(whole, "dt"));
        const auto d = wave::testing_support::expect_same_results(whole, half, tiers::kernel, kind);
        std::printf("%s source: mirror half against the whole plate, worst %.3g (relative to max |u|), "
                    "energy %.3g\n", kind, std::max(d.receivers, d.snapshots), d.energy);
    }
    wave::Scene off = wave::parse_scene_file(scene_file("test/efit_symmetry.toml"));
    off.source.center = 0.045;
    wave::RunContext ctx;
    ctx.quiet = true;
    try {
        (void)efit::run_efit(off, ctx, efit::EfitOptions{true});
        ADD_FAILURE() << "an off-centre source ran with --mirror-x1";
    } catch (const wave::BadInput& e) {
        EXPECT_NE(std::string(e.what()).find("source.center"), std::string::npos) << e.what();
    }
}

// Tier: kernel identity (bitwise). Temporal blocking changes nothing: whole runs with blocks of 3
// and 16 steps (the receivers and displacement fields integrated inside leapfrog_block, the
// blocks cut at the snapshots) give the receivers, snapshots and energies of the run step by
// step, bit for bit, on 1 and 2 threads, whole plate and mirror half, both sources, with a
// receiver on the row where the block would split the grid (the split moves off it).
TEST(EfitProperties, TimeBlocksChangeNothing) {
    for (const char* kind : {"displacement", "traction"})
        for (bool mirror : {false, true})
            for (int threads : {1, 2}) {
                wave::Scene s = wave::parse_scene_file(scene_file("test/efit_symmetry.toml"));
                s.output.energy = true;
                s.efit.spacing = 0.25e-3;  // 400 x 200 cells: above the kernels' threshold for threads
                s.receivers.push_back({"split", 0.06, 0.025});
                if (std::string(kind) == "traction") {
                    s.source.kind = wave::SourceKind::traction;
                    s.source.time_function.amplitude = 1e6;
                }
                wave::RunContext ctx;
                ctx.quiet = true;
                ctx.threads = threads;
                omp_set_num_threads(threads);
                efit::EfitOptions one{mirror};
                one.time_block = 1;
                const wave::Results base = efit::run_efit(s, ctx, one);
                for (std::int64_t m : {3, 16}) {
                    efit::EfitOptions opt{mirror};
                    opt.time_block = m;
                    const wave::Results r = efit::run_efit(s, ctx, opt);
                    const std::string what = std::string(kind) + (mirror ? ", mirror" : "") + ", " +
                                             std::to_string(threads) + " threads, blocks of " + std::to_string(m);
                    EXPECT_EQ(attribute(r, "time_block"), static_cast<double>(m)) << what;
                    ASSERT_EQ(r.receivers.size(), base.receivers.size()) << what;
                    for (std::size_t k = 0; k < r.receivers.size(); ++k) {
                        EXPECT_EQ(r.receivers[k].t, base.receivers[k].t) << what;
                        EXPECT_EQ(r.receivers[k].u1, base.receivers[k].u1) << what << " " << r.receivers[k].name;
                        EXPECT_EQ(r.receivers[k].u3, base.receivers[k].u3) << what << " " << r.receivers[k].name;
                    }
                    ASSERT_EQ(r.snapshots.size(), base.snapshots.size()) << what;
                    for (std::size_t k = 0; k < r.snapshots.size(); ++k) {
                        EXPECT_EQ(r.snapshots[k].u1, base.snapshots[k].u1) << what;
                        EXPECT_EQ(r.snapshots[k].u3, base.snapshots[k].u3) << what;
                    }
                    EXPECT_EQ(r.energy.kinetic, base.energy.kinetic) << what;
                    EXPECT_EQ(r.energy.strain, base.energy.strain) << what;
                }
            }
    omp_set_num_threads(omp_get_num_procs());
}

// Tier: the energy criterion (energy_range_criterion, energy_trend_criterion), plus round-off
// accumulated over the run (round_off_over_10k_steps) for the leap-frog invariant itself. After the pulse the patch is clamped (v3 = 0 there, no work is
// done), so E = (1/2) v^{n-1/2} M v^{n+1/2} + (1/2) T^n C^-1 T^n must stay constant over the
// ~10 000 remaining steps of the small block: no drift (relative range) and no trend (the slope
// of a straight-line fit times the duration).
TEST(EfitProperties, EnergyConstantAfterThePulse) {
    for (const char* kind : {"displacement", "traction"}) {
        wave::Scene s = wave::parse_scene_file(scene_file("test/efit_energy.toml"));
        if (std::string(kind) == "traction") {
            s.source.kind = wave::SourceKind::traction;
            s.source.time_function.amplitude = 1e6;
        }
        const wave::Results r = run_scene(s);
        const double t_end_source = s.source.time_function.support_end();
        const double dt = attribute(r, "dt");
        std::vector<double> t, e;
        for (std::size_t i = 0; i < r.energy.t.size(); ++i)
            if (r.energy.t[i] > t_end_source + dt) {
                t.push_back(r.energy.t[i]);
                e.push_back(r.energy.kinetic[i] + r.energy.strain[i]);
            }
        ASSERT_GT(t.size(), 900u);
        const double steps = (t.back() - t.front()) / dt;
        EXPECT_GT(steps, 9990.0);
        const double e0 = e.front();
        ASSERT_GT(e0, 0.0);
        const auto [lo, hi] = std::minmax_element(e.begin(), e.end());
        const double range = (*hi - *lo) / e0;
        // Least-squares slope.
        double mt = 0, me = 0;
        for (std::size_t i = 0; i < t.size(); ++i) mt += t[i], me += e[i];
        mt /= static_cast<double>(t.size());
        me /= static_cast<double>(t.size());
        double stt = 0, ste = 0;
        for (std::size_t i = 0; i < t.size(); ++i) {
            stt += (t[i] - mt) * (t[i] - mt);
            ste += (t[i] - mt) * (e[i] - me);
        }
        const double trend = std::abs(ste / stt) * (t.back() - t.front()) / e0;
        std::printf("%s source: %.0f steps after the pulse, energy range %.3g, trend %.3g (relative)\n",
                    kind, steps, range, trend);
        EXPECT_LT(range, energy_range_criterion);
        EXPECT_LT(trend, energy_trend_criterion);
        EXPECT_LT(range, round_off_over_10k_steps);  // the invariant is exact up to round-off
        // The kinetic and strain parts exchange energy (the test is not trivially constant).
        const auto [klo, khi] = std::minmax_element(r.energy.kinetic.begin() + static_cast<std::ptrdiff_t>(r.energy.t.size() - t.size()),
                                                    r.energy.kinetic.end());
        EXPECT_GT((*khi - *klo) / e0, kinetic_exchange_min);
    }
}

}  // namespace
