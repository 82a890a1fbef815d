// The arrival-time offset of a plane P wave from a full-width displacement source (the diagnostic
// behind the variants' boundary finding; mps/tools/plane_wave_offset.cpp prints it, the tests
// assert it). A steel lattice wide enough that nothing from its side faces reaches the centre
// column by the end; u3 at depth D on the centre column against the exact s(t - D / c_P), s the
// raised cosine of period 0.5 us; the best time shift (positive: the MPS is early) and the rel-L2
// before and after removing it. A shift that does not change with D but scales with l0 is an
// offset of the wave's origin (source / boundary treatment), not a phase-speed error.
#pragma once

#include "mps/model.hpp"

namespace wave::mps {

// row: the source on the cell lattice's top row (x3 = l0/2); face: the same lattice with the source
// extrapolated to the face (--source-at-face); lattice: the face-aligned lattice (mps.boundary =
// face), the source on its top row, the face itself.
enum class PlaneWaveSource { row, face, lattice };

struct PlaneWaveOffset {
    double shift_s = 0.0;      // best shift (s), positive: early
    double shift_l0_cp = 0.0;  // the same in units of l0 / c_P
    double rel_l2 = 0.0;       // before the shift
    double rel_l2_shifted = 0.0;
    double dt = 0.0;
    std::int64_t n1 = 0, n3 = 0;
};

// Throws BadInput for face / lattice with the seed. Runs on the calling thread's OpenMP setting.
// The material defaults to the steel of the seed's plate; the wave is the qP wave along x3,
// c = sqrt(C33 / rho).
inline const wave::Material kPlaneWaveSteel{7850.0, 282.7e9, 121.1e9, 282.7e9, 80.8e9};
// stabilisation: drp's moduli (model.hpp Stabilisation; axis only with drp).
[[nodiscard]] PlaneWaveOffset plane_wave_offset(Variant variant, PlaneWaveSource source, double l0, double courant,
                                                double depth, const wave::Material& material = kPlaneWaveSteel,
                                                Stabilisation stabilisation = Stabilisation::isotropic);

}  // namespace wave::mps
