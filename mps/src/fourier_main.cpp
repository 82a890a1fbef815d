// mps_fourier: the Fourier table of an MPS variant (mps/include/mps/fourier.hpp) as JSON, e.g.
//   mps_fourier --variant drp --material steel -o results/mps_fourier_drp.json
#include <cstdio>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>

#include "mps/fourier.hpp"
#include "wave/scene.hpp"

int main(int argc, char** argv) {
    CLI::App app{"Fourier (plane-wave) table of an MPS variant's interior operator"};
    std::string variant = "seed", material = "steel", out;
    double re = 2.1;
    app.add_option("--variant", variant, wave::join_choices(wave::kMpsVariants))->check(CLI::IsMember(wave::kMpsVariants));
    app.add_option("--material", material, "steel | cfrp | lambda_mu")->check(CLI::IsMember({"steel", "cfrp", "lambda_mu"}));
    app.add_option("--re", re, "re / l0");
    app.add_option("-o,--output", out, "JSON file (default: stdout)");
    CLI11_PARSE(app, argc, argv);
    try {
        wave::mps::ModelSettings s;
        s.l0 = 1e-4, s.re_over_l0 = re, s.variant = wave::mps::parse_variant(variant);
        if (material == "steel") s.material = wave::Material{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9};
        if (material == "cfrp") s.material = wave::Material{1600.0, 125.5e9, 8.0e9, 15.1e9, 6.5e9};
        if (material == "lambda_mu") s.material = wave::Material{1000.0, 3e9, 1e9, 3e9, 1e9};
        const std::string j = wave::mps::fourier_table_json(s, material);
        if (out.empty()) {
            std::cout << j;
        } else {
            std::ofstream f(out);
            f << j;
            if (!f) {
                std::fprintf(stderr, "mps_fourier: cannot write %s\n", out.c_str());
                return 2;
            }
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "mps_fourier: %s\n", e.what());
        return 2;
    }
    return 0;
}
