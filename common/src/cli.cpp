#include "wave/cli.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>
#include <omp.h>

#include "wave/monitor.hpp"
#include "wave/progress.hpp"
#include "wave/results.hpp"
#include "wave/scene.hpp"

namespace wave {

namespace {

double& spacing_of(Scene& s, const std::string& method) {
    if (method == "mps") return s.mps.spacing;
    if (method == "efit") return s.efit.spacing;
    return s.fem.cell_size;
}

double machine_memory_bytes() {
    const long pages = ::sysconf(_SC_PHYS_PAGES);
    const long size = ::sysconf(_SC_PAGE_SIZE);
    return pages > 0 && size > 0 ? static_cast<double>(pages) * static_cast<double>(size) : 8e9;
}

std::string json_string(const std::string& v) {
    std::string out = "\"";
    for (char c : v) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
    return out + "\"";
}

// What the harness asks before it trusts a cached run or a stored reference, and the names it
// would otherwise copy: the method's spacing key and its default, every choice a scene offers.
std::string describe(const SolverDescription& solver) {
    Scene defaults;
    char number[64];
    std::snprintf(number, sizeof number, "%.17g", spacing_of(defaults, solver.method));
    const char* key = solver.method == "mps" ? "mps.spacing" : solver.method == "efit" ? "efit.spacing" : "fem.cell_size";
    std::string out = "{\"method\": " + json_string(solver.method) +
                      ", \"numerics_version\": " + std::to_string(solver.numerics_version) +
                      ", \"version\": " + json_string(suite_version()) + ", \"spacing_key\": " + json_string(key) +
                      ", \"default_spacing\": " + number + ", \"choices\": {";
    for (std::size_t i = 0; i < kSceneChoices.size(); ++i) {
        out += (i ? ", " : "") + json_string(kSceneChoices[i].key) + ": [";
        const auto& values = *kSceneChoices[i].values;
        for (std::size_t j = 0; j < values.size(); ++j) out += (j ? ", " : "") + json_string(values[j]);
        out += "]";
    }
    return out + "}}";
}

}  // namespace

int solver_main(int argc, char** argv, const SolverDescription& solver) {
    const std::string prog = solver.method + "_solver";
    if (solver.numerics_version < 1) {
        std::fprintf(stderr, "%s: error: no numerics version declared\n", prog.c_str());
        return 1;
    }
    // --describe stands alone (no scene, no output): what the harness asks before it trusts a
    // cached run or a stored reference.
    if (argc == 2 && std::string(argv[1]) == "--describe") {
        std::printf("%s\n", describe(solver).c_str());
        return exit_ok;
    }
    CLI::App app{solver.summary, prog};
    std::string scene_path, output;
    double spacing = NAN, courant = NAN, end = NAN;
    int threads = 0;
    bool quiet = false, force = false;
    app.add_option("scene", scene_path, "Scene file (TOML)")->required();
    app.add_option("-o,--output", output, "Results file (HDF5); written only when the run ends")
        ->required();
    app.add_option("--spacing", spacing, "Override the method's spacing (m)");
    app.add_option("--courant", courant, "Override time.courant (fraction of the stable dt)");
    app.add_option("--end", end, "Override time.end (s)");
    app.add_option("--threads", threads, "OpenMP threads (default: all cores)");
    app.add_flag("--quiet", quiet, "No progress output");
    app.add_flag("--force", force, "Run above the stability limit (courant > 1)");
    CheckpointSettings ck;
    app.add_option("--checkpoint", ck.path,
                   "Write the run's state to FILE (atomically: the previous one stays whole until the new one "
                   "is complete) every --checkpoint-every seconds and on SIGTERM, which then stops the run with "
                   "exit code 75");
    app.add_option("--checkpoint-every", ck.every_s, "Wall seconds between checkpoints (default: only on SIGTERM)");
    app.add_option("--restart", ck.restart,
                   "Continue from the checkpoint FILE of the same run (scene, options, spacing, dt, solver, "
                   "numerics version, threads, processes); the results equal an uninterrupted run's bit for bit");
    app.add_option("--stop-at-step", ck.stop_at_step,
                   "Write the checkpoint at step K and stop with exit code 75, as SIGTERM would (for tests)");
    bool describe = false;
    app.add_flag("--describe", describe,
                 "Print the method, numerics version, suite version, spacing key and default and the "
                 "scene's choices as JSON and exit (alone)");
    if (solver.add_options) solver.add_options(app);

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "%s: error: %s (see --help)\n", prog.c_str(), e.what());
        return exit_bad_input;
    }

    auto bad = [&](const std::string& what) {
        std::fprintf(stderr, "%s: error: %s\n", prog.c_str(), what.c_str());
        return exit_bad_input;
    };
    if (app.count("--spacing") && !(spacing > 0.0 && std::isfinite(spacing)))
        return bad("--spacing: must be a positive length in m");
    if (app.count("--courant") && !(courant > 0.0 && std::isfinite(courant)))
        return bad("--courant: must be > 0");
    if (app.count("--courant") && courant > 1.0 && !force)
        return bad("--courant: " + std::to_string(courant) + " is above 1; add --force to run it");
    if (app.count("--end") && !(end > 0.0 && std::isfinite(end))) return bad("--end: must be > 0");
    if (threads < 0) return bad("--threads: must be >= 0");
    if (app.count("--checkpoint-every") && !(ck.every_s > 0.0 && std::isfinite(ck.every_s)))
        return bad("--checkpoint-every: must be a positive number of seconds");
    if ((app.count("--checkpoint-every") || app.count("--stop-at-step")) && ck.path.empty())
        return bad(std::string(app.count("--checkpoint-every") ? "--checkpoint-every" : "--stop-at-step") +
                   ": needs --checkpoint FILE");
    if (app.count("--stop-at-step") && ck.stop_at_step < 1) return bad("--stop-at-step: must be >= 1");
    if (!ck.path.empty() && ck.path == output) return bad("--checkpoint: must not be the results file -o");
    try {
        (void)progress_every_s();
    } catch (const std::invalid_argument& e) {
        return bad(e.what());
    }

    Scene scene;
    try {
        scene = parse_scene_file(scene_path);
        if (app.count("--spacing")) spacing_of(scene, solver.method) = spacing;
        if (app.count("--courant")) scene.time.courant = courant;
        if (app.count("--end")) scene.time.end = end, scene.time.end_auto = false;
        if (solver.apply_options) solver.apply_options(scene);
        scene.validate(force);
    } catch (const SceneError& e) {
        return bad(e.what());
    } catch (const BadInput& e) {
        return bad(e.what());
    }

    try {
        check_output_writable(output);
    } catch (const std::exception& e) {
        return bad(e.what());
    }

    if (solver.estimate_memory_bytes) {
        double need = 0.0;
        try {
            need = solver.estimate_memory_bytes(scene);
        } catch (const BadInput& e) {
            return bad(e.what());
        } catch (const SceneError& e) {
            return bad(e.what());
        }
        const double have = machine_memory_bytes();
        if (need > 0.8 * have) {
            char buf[256];
            std::snprintf(buf, sizeof buf,
                          "--spacing / %s spacing %.4g m: the run needs about %.1f GiB, more than "
                          "80%% of this machine's %.1f GiB",
                          solver.method.c_str(), spacing_of(scene, solver.method),
                          need / 1073741824.0, have / 1073741824.0);
            return bad(buf);
        }
    }

    if (threads > 0) omp_set_num_threads(threads);
    RunContext ctx;
    ctx.threads = omp_get_max_threads();
    ctx.quiet = quiet;
    ctx.force = force;
    // What a checkpoint must match (the plan adds spacing, dt, step count and processes): every
    // option given but those that only say where files go or how much is printed.
    ck.identity["method"] = solver.method;
    ck.identity["numerics_version"] = std::to_string(solver.numerics_version);
    ck.identity["scene"] = scene.text;
    ck.identity["threads"] = std::to_string(ctx.threads);
    std::string options;
    for (const CLI::Option* o : app.get_options()) {
        if (!o->count()) continue;
        bool skip = false;
        // (--spacing, --courant and --end are in the identity as the spacing, dt and step count.)
        for (const char* n : {"scene", "--help", "--output", "--quiet", "--threads", "--checkpoint",
                              "--checkpoint-every", "--restart", "--stop-at-step", "--spacing", "--courant", "--end"})
            skip = skip || o->check_name(n);
        if (skip) continue;
        options += (options.empty() ? "" : " ") + o->get_name(true, true);
        for (const std::string& v : o->results()) options += " " + v;
    }
    ck.identity["options"] = options;
    ctx.checkpoint = ck;
    install_interrupt_handler();

    Results results;
    try {
        results = solver.run(scene, ctx);
    } catch (const BlowUp& e) {
        std::fprintf(stderr, "%s: error: %s\n", prog.c_str(), e.what());
        return exit_blew_up;
    } catch (const Interrupted&) {
        std::fprintf(stderr, "%s: interrupted; no results written\n", prog.c_str());
        return exit_interrupted;
    } catch (const Preempted& e) {
        if (solver.writes_results)
            std::fprintf(stderr, "%s: stopped at step %lld of %lld; checkpoint written to %s; continue with --restart %s\n",
                         prog.c_str(), static_cast<long long>(e.step), static_cast<long long>(e.n_steps),
                         e.path.c_str(), e.path.c_str());
        return exit_preempted;
    } catch (const CheckpointError& e) {
        return bad(e.what());
    } catch (const ResultsWriteError& e) {
        std::fprintf(stderr, "%s: error: %s; no results written\n", prog.c_str(), e.what());
        return exit_cannot_write;
    } catch (const BadInput& e) {
        return bad(e.what());
    } catch (const SceneError& e) {
        return bad(e.what());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: error: %s\n", prog.c_str(), e.what());
        return 1;
    }

    // From here on the processes of a distributed run may reach different codes (a signal after the
    // last step reached one of them; only rank 0 writes), so every one of them comes through here
    // and they agree: first whether to write at all, then on the code once rank 0 has written.
    const auto agree = [&](int c) { return solver.agree_on_exit_code ? solver.agree_on_exit_code(c) : c; };
    int code = interrupt_requested() ? exit_interrupted : exit_ok;
    if (agree(code) == exit_interrupted) {
        std::fprintf(stderr, "%s: interrupted; no results written\n", prog.c_str());
        return exit_interrupted;
    }
    try {
        results.set("numerics_version", static_cast<std::int64_t>(solver.numerics_version));
        if (solver.writes_results) write_results(output, scene, results);
    } catch (const ResultsWriteError& e) {
        std::fprintf(stderr, "%s: error: %s; no results written\n", prog.c_str(), e.what());
        code = exit_cannot_write;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: error: %s\n", prog.c_str(), e.what());
        code = 1;
    }
    return agree(code);
}

}  // namespace wave
