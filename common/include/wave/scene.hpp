// The scene: one TOML file that fully describes a run (../shared/spec/scenes_and_contract.md §2).
// Read once, validated once, then a plain struct that the three solvers share.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "wave/material.hpp"
#include "wave/time_function.hpp"

namespace wave {

// Every validation failure is one of these: the message is one line, "file: key: what is wrong".
class SceneError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

enum class SourceKind { displacement, traction };

// Spatial profile of the source over the patch: uniform (the seed) or a Hann taper, the smooth
// variant used by the convergence-order tests.
enum class SourceProfile { uniform, hann };

struct Source {
    SourceKind kind = SourceKind::displacement;
    double center = 0.0;  // x1 of the patch centre on the top face x3 = 0 (m)
    double width = 0.0;   // patch width a (m)
    SourceProfile profile = SourceProfile::uniform;
    TimeFunction time_function;

    // Weight of the source at x1: 0 outside the patch, 1 (uniform) or cos^2 (hann) inside.
    [[nodiscard]] double profile_at(double x1) const;
    [[nodiscard]] bool on_patch(double x1) const;
};

struct Receiver {
    std::string name;
    double x1 = 0.0;
    double x3 = 0.0;
};

struct TimeSettings {
    double end = 0.0;   // resolved end time (s); for end = "auto" derived from the receivers
    bool end_auto = false;
    double courant = 0.5;
};

struct SnapshotSettings {
    std::vector<double> times;
    double spacing = 0.25e-3;
};

struct OutputSettings {
    bool energy = false;       // write /energy (kinetic + strain) history
    int energy_interval = 10;  // steps between energy samples
    int receiver_interval = 1; // steps between receiver samples
};

// The values each string-valued scene key allows, in one place: the parser checks them, the
// solvers' options offer them, and `<solver> --describe` prints them for the harness.
// MPS operator variants (mps/README.md "Variants"): "seed" is formulation.md §2; "corrected" and
// "drp" are variational (a least-squares gradient, drp with a dispersion-optimised stencil);
// "lsmps" a least-squares fit of order 2.
inline const std::vector<std::string> kMpsVariants{"seed", "corrected", "lsmps", "drp"};
// Where the MPS lattice sits (mps/README.md "Boundary"): "cell" (the seed's: particles at the cell
// centres) or "face" (particles on the faces, volume fractions 1/2 and 1/4; variants only).
inline const std::vector<std::string> kMpsBoundaries{"cell", "face"};
// How the MPS meets a displacement patch's edges (mps/README.md "Patch edge"): "auto" (the
// variants: "spring" on a uniform patch; the seed: "prescribed"), "spring" (the particle nearest an
// edge tied to s(t) by a spring calibrated on the lattice, so that the discrete patch is as wide as
// the scene's), "prescribed" (every particle whose centre lies on the patch follows s(t)).
inline const std::vector<std::string> kMpsPatchEdges{"auto", "spring", "prescribed"};
// The drp variant's stabilisation moduli (mps/README.md "Axis moduli"): "isotropic" (one kappa,
// kDrpKappaOverC55 C55: the design for steel) or "axis" (one per axis and component, from the
// material's own axis moduli: sixth order along the axes where the time step allows).
inline const std::vector<std::string> kMpsStabilisations{"isotropic", "axis"};
inline const std::vector<std::string> kMpsRotations{"polar", "bond", "none"};
// Which equations the MPS discretises (mps/include/mps/kernels.hpp Kinematics): "small_strain"
// (linear elastodynamics, what every reference solves: the default) or "green_lagrange"
// (geometrically exact, for large deformation).
inline const std::vector<std::string> kMpsKinematics{"small_strain", "green_lagrange"};
inline const std::vector<std::string> kMpsN0{"mean", "interior"};
inline const std::vector<std::string> kMpsNeighbours{"auto", "stencil", "list"};
inline const std::vector<std::string> kSourceKinds{"displacement", "traction"};
inline const std::vector<std::string> kSourceProfiles{"uniform", "hann"};
inline const std::vector<std::string> kTimeFunctions{"raised_cosine", "ricker"};

struct SceneChoice {
    const char* key;  // section.key
    const std::vector<std::string>* values;
};
inline const std::vector<SceneChoice> kSceneChoices{
    {"source.kind", &kSourceKinds},      {"source.profile", &kSourceProfiles},
    {"source.time_function", &kTimeFunctions}, {"mps.n0", &kMpsN0},
    {"mps.rotation", &kMpsRotations},    {"mps.neighbours", &kMpsNeighbours},
    {"mps.variant", &kMpsVariants},      {"mps.boundary", &kMpsBoundaries},
    {"mps.kinematics", &kMpsKinematics}, {"mps.patch_edge", &kMpsPatchEdges},
    {"mps.stabilisation", &kMpsStabilisations}};

// "a | b | c": the values for a --help line.
[[nodiscard]] std::string join_choices(const std::vector<std::string>& values, const char* sep = " | ");

struct MpsSettings {
    double spacing = 0.1e-3;
    double re_over_l0 = 2.1;
    std::string n0 = "mean";        // "mean" | "interior"
    std::string rotation = "polar"; // "polar" | "bond" | "none"
    double jitter = 0.0;            // fraction of l0
    std::int64_t seed = 1;
    std::string neighbours = "auto"; // "auto" | "stencil" | "list"
    std::string variant = "seed";    // one of kMpsVariants; "seed" is the seed's formulation
    std::string boundary = "cell";   // one of kMpsBoundaries
    std::string kinematics = "small_strain";  // one of kMpsKinematics
    std::string patch_edge = "auto";          // one of kMpsPatchEdges
    std::string stabilisation = "isotropic";  // one of kMpsStabilisations (drp only)
};

struct EfitSettings {
    double spacing = 0.05e-3;
};

struct FemSettings {
    double cell_size = 0.5e-3;
    int degree = 4;
};

struct Scene {
    std::string name;
    std::string path;  // where it was read from (for messages)
    std::string text;  // the full TOML text, stored in every results file
    double width = 0.0;
    double height = 0.0;
    Material material;
    Source source;
    TimeSettings time;
    std::vector<Receiver> receivers;
    SnapshotSettings snapshots;
    OutputSettings output;
    MpsSettings mps;
    EfitSettings efit;
    FemSettings fem;

    // Re-check the invariants after command-line overrides (spacing, courant, end time).
    // allow_courant_above_one is --force.
    void validate(bool allow_courant_above_one = false) const;
};

// Parse and validate. Throws SceneError with "label: key: message".
[[nodiscard]] Scene parse_scene_string(const std::string& text, const std::string& label);
[[nodiscard]] Scene parse_scene_file(const std::string& path);

// The derived end time for end = "auto": the latest qS arrival over the receivers (straight ray
// from the patch centre at the qS group speed of that direction) plus a window of
// 4 source durations. Documented in README.md.
[[nodiscard]] double auto_end_time(const Scene& scene);

}  // namespace wave
