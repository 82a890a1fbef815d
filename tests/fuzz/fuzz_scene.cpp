// libFuzzer target for the scene parser: any input must either parse into a valid Scene or be
// refused with a SceneError (a one-line message). Anything else -- another exception, a crash,
// a sanitizer report, a leak -- is a bug. Built with clang (-fsanitize=fuzzer,address,undefined)
// by run_fuzz.sh, with toml++ compiled header-only so the TOML parser is instrumented too.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "wave/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const wave::Scene s = wave::parse_scene_string(text, "fuzz.toml");
        // A scene that parsed must satisfy its own invariants.
        s.validate(true);
    } catch (const wave::SceneError& e) {
        const std::string m = e.what();
        if (m.rfind("fuzz.toml: ", 0) != 0 || m.find('\n') != std::string::npos) std::abort();
    }
    return 0;
}
