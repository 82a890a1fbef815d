// mps_plane_wave: the arrival-time offset of a plane P wave from a full-width displacement source
// (mps/include/mps/plane_wave.hpp).
//   mps_plane_wave VARIANT row|face|lattice L0 COURANT DEPTH [RHO C11 C13 C33 C55 [isotropic|axis]]
//   (default: steel; the last: drp's stabilisation moduli, mps/README.md "Axis moduli")
#include <cstdio>
#include <cstdlib>
#include <string>

#include <omp.h>

#include "mps/plane_wave.hpp"
#include "wave/cli.hpp"

using namespace wave::mps;

int main(int argc, char** argv) {
    if (argc < 6) {
        std::fprintf(stderr, "usage: mps_plane_wave seed|corrected|lsmps|drp row|face|lattice L0 COURANT DEPTH [RHO C11 C13 C33 C55 [isotropic|axis]]\n");
        return 2;
    }
    omp_set_num_threads(1);
    try {
        const Variant v = parse_variant(argv[1]);
        const std::string mode = argv[2];
        if (mode != "row" && mode != "face" && mode != "lattice")
            throw wave::BadInput(mode + ": not one of row, face, lattice");
        const PlaneWaveSource src = mode == "row" ? PlaneWaveSource::row
                                    : mode == "face" ? PlaneWaveSource::face
                                                     : PlaneWaveSource::lattice;
        const double l0 = std::atof(argv[3]), courant = std::atof(argv[4]), D = std::atof(argv[5]);
        if (!(l0 > 0) || !(courant > 0) || !(D > 0)) throw wave::BadInput("L0, COURANT and DEPTH must be positive numbers");
        wave::Material m = kPlaneWaveSteel;
        Stabilisation stab = Stabilisation::isotropic;
        if (argc > 6) {
            if (argc != 11 && argc != 12) throw wave::BadInput("the material needs all five of RHO C11 C13 C33 C55");
            if (argc == 12) stab = parse_stabilisation(argv[11]);
            m = wave::Material{std::atof(argv[6]), std::atof(argv[7]), std::atof(argv[8]), std::atof(argv[9]), std::atof(argv[10])};
            if (!(m.rho > 0) || !(m.C11 > 0) || !(m.C33 > 0) || !(m.C55 > 0))
                throw wave::BadInput("RHO, C11, C33 and C55 must be positive numbers");
        }
        const PlaneWaveOffset r = plane_wave_offset(v, src, l0, courant, D, m, stab);
        std::printf("%s %s l0 = %g m, courant %g, depth %g m (lattice %lld x %lld, dt %.3g ns): rel-L2 %.4f; best shift "
                    "%+.2f ns = %+.3f l0/c_P (positive: early); rel-L2 after the shift %.4f\n",
                    argv[1], argv[2], l0, courant, D, static_cast<long long>(r.n1), static_cast<long long>(r.n3),
                    r.dt * 1e9, r.rel_l2, r.shift_s * 1e9, r.shift_l0_cp, r.rel_l2_shifted);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "mps_plane_wave: %s\n", e.what());
        return 2;
    }
    return 0;
}
