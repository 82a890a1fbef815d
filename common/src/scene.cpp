#include "wave/scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>

#include <toml++/toml.h>

namespace wave {

namespace {

// Control characters (a newline from an escaped "\n" in a TOML string, or one toml++ quotes in
// its own message) as \xNN, so that every SceneError is one line.
std::string one_line(const std::string& text) {
    std::string out;
    out.reserve(text.size());
    for (char c : text) {
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
            char esc[8];
            std::snprintf(esc, sizeof esc, "\\x%02x", static_cast<unsigned char>(c));
            out += esc;
        } else {
            out += c;
        }
    }
    return out;
}

std::string fmt_number(double x) {
    std::ostringstream s;
    s.precision(6);
    s << x;
    return s.str();
}

const char* type_name(const toml::node& n) {
    switch (n.type()) {
        case toml::node_type::string: return "a string";
        case toml::node_type::integer: return "an integer";
        case toml::node_type::floating_point: return "a float";
        case toml::node_type::boolean: return "a boolean";
        case toml::node_type::array: return "an array";
        case toml::node_type::table: return "a table";
        default: return "a date/time";
    }
}

// Reads typed values out of the TOML tree and turns every problem into one SceneError line.
class Reader {
public:
    explicit Reader(std::string label) : label_(std::move(label)) {}

    [[noreturn]] void fail(std::string_view key, const std::string& what) const {
        // `what` may quote a value from the file, which may hold escaped newlines or other
        // control characters ("a\nb" in TOML): the message stays one line.
        throw SceneError(label_ + ": " + std::string(key) + ": " + one_line(what));
    }

    static std::string join(std::string_view section, std::string_view key) {
        return section.empty() ? std::string(key) : std::string(section) + "." + std::string(key);
    }

    void only_keys(const toml::table& t, std::string_view section,
                   std::initializer_list<std::string_view> allowed) const {
        for (auto&& [k, v] : t) {
            if (std::find(allowed.begin(), allowed.end(), k.str()) == allowed.end()) {
                std::string list;
                for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
                fail(join(section, k.str()), "unknown key (allowed here: " + list + ")");
            }
        }
    }

    const toml::table* table(const toml::table& t, std::string_view key, bool required) const {
        const toml::node* n = t.get(key);
        if (!n) {
            if (required) fail(key, "missing required section [" + std::string(key) + "]");
            return nullptr;
        }
        if (!n->is_table()) fail(key, std::string("expected a table, got ") + type_name(*n));
        return n->as_table();
    }

    std::optional<double> number(const toml::table& t, std::string_view section,
                                 std::string_view key, bool required) const {
        const toml::node* n = t.get(key);
        if (!n) {
            if (required) fail(join(section, key), "missing required key");
            return std::nullopt;
        }
        if (!n->is_number())
            fail(join(section, key), std::string("expected a number, got ") + type_name(*n));
        const double x = n->value<double>().value();
        if (!std::isfinite(x)) fail(join(section, key), "must be finite");
        return x;
    }

    double number_or(const toml::table* t, std::string_view section, std::string_view key,
                     double fallback) const {
        if (!t) return fallback;
        return number(*t, section, key, false).value_or(fallback);
    }

    std::optional<std::int64_t> integer(const toml::table& t, std::string_view section,
                                        std::string_view key, bool required) const {
        const toml::node* n = t.get(key);
        if (!n) {
            if (required) fail(join(section, key), "missing required key");
            return std::nullopt;
        }
        if (!n->is_integer())
            fail(join(section, key), std::string("expected an integer, got ") + type_name(*n));
        return n->value<std::int64_t>().value();
    }

    std::optional<std::string> string(const toml::table& t, std::string_view section,
                                      std::string_view key, bool required) const {
        const toml::node* n = t.get(key);
        if (!n) {
            if (required) fail(join(section, key), "missing required key");
            return std::nullopt;
        }
        if (!n->is_string())
            fail(join(section, key), std::string("expected a string, got ") + type_name(*n));
        return n->value<std::string>().value();
    }

    std::string choice(const toml::table* t, std::string_view section, std::string_view key,
                       std::string fallback, const std::vector<std::string>& options,
                       bool required = false) const {
        std::string v = fallback;
        if (t) {
            if (auto s = string(*t, section, key, required)) v = *s;
        } else if (required) {
            fail(join(section, key), "missing required key");
        }
        check_choice(join(section, key), v, options);
        return v;
    }

    void check_choice(const std::string& key, const std::string& v,
                      const std::vector<std::string>& options) const {
        if (std::find(options.begin(), options.end(), v) != options.end()) return;
        std::string list;
        for (auto o : options) list += (list.empty() ? "\"" : ", \"") + std::string(o) + "\"";
        fail(key, "\"" + v + "\" is not one of " + list);
    }

    std::optional<bool> boolean(const toml::table* t, std::string_view section,
                                std::string_view key) const {
        if (!t) return std::nullopt;
        const toml::node* n = t->get(key);
        if (!n) return std::nullopt;
        if (!n->is_boolean())
            fail(join(section, key), std::string("expected a boolean, got ") + type_name(*n));
        return n->value<bool>().value();
    }

    const std::string& label() const { return label_; }

private:
    std::string label_;
};

void require(bool ok, const std::string& label, std::string_view key, const std::string& what) {
    if (!ok) throw SceneError(label + ": " + std::string(key) + ": " + one_line(what));
}

// True when `length` is an integer multiple of `h` (to 1e-6 relative).
bool divides(double length, double h) {
    const double n = length / h;
    return std::abs(n - std::round(n)) < 1e-6 * std::max(1.0, n);
}

}  // namespace

double Source::profile_at(double x1) const {
    if (!on_patch(x1)) return 0.0;
    if (profile == SourceProfile::uniform) return 1.0;
    const double c = std::cos(std::numbers::pi * (x1 - center) / width);
    return c * c;
}

bool Source::on_patch(double x1) const {
    // A small tolerance so that lattice points exactly on a patch edge count as inside.
    return std::abs(x1 - center) <= 0.5 * width * (1.0 + 1e-12);
}

Scene parse_scene_string(const std::string& text, const std::string& label) {
    // Scene files are plain ASCII. toml++ 3.3.0 (Debian 12) reaches __builtin_unreachable in its
    // non-ASCII whitespace test for code points such as U+00A1..U+0499 (found by the fuzz test in
    // tests/fuzz/): undefined behaviour in the release library, so such input never reaches it.
    std::size_t line = 1;
    for (unsigned char c : text) {
        if (c == '\n') ++line;
        if (c >= 0x80)
            throw SceneError(label + ": line " + std::to_string(line) +
                             ": non-ASCII character (scene files must be plain ASCII)");
    }
    toml::table root;
    try {
        root = toml::parse(text, label);
    } catch (const toml::parse_error& e) {
        std::ostringstream s;
        s << label << ": line " << e.source().begin.line << ": malformed TOML: ";
        // toml++ quotes the offending character, which may be a newline or another control
        // character: escape them so the message stays one line.
        s << one_line(std::string(e.description()));
        throw SceneError(s.str());
    }
    Reader r(label);
    r.only_keys(root, "",
                {"name", "domain", "material", "source", "time", "receivers", "snapshots",
                 "output", "mps", "efit", "fem"});

    Scene s;
    s.path = label;
    s.text = text;
    s.name = r.string(root, "", "name", true).value();
    if (s.name.empty()) r.fail("name", "must not be empty");

    const toml::table* dom = r.table(root, "domain", true);
    r.only_keys(*dom, "domain", {"width", "height"});
    s.width = r.number(*dom, "domain", "width", true).value();
    s.height = r.number(*dom, "domain", "height", true).value();

    const toml::table* mat = r.table(root, "material", true);
    r.only_keys(*mat, "material", {"rho", "C11", "C13", "C33", "C55"});
    s.material.rho = r.number(*mat, "material", "rho", true).value();
    s.material.C11 = r.number(*mat, "material", "C11", true).value();
    s.material.C13 = r.number(*mat, "material", "C13", true).value();
    s.material.C33 = r.number(*mat, "material", "C33", true).value();
    s.material.C55 = r.number(*mat, "material", "C55", true).value();

    const toml::table* src = r.table(root, "source", true);
    r.only_keys(*src, "source",
                {"kind", "center", "width", "time_function", "amplitude", "period", "frequency",
                 "delay", "profile"});
    const std::string kind =
        r.choice(src, "source", "kind", "", kSourceKinds, true);
    s.source.kind = kind == "traction" ? SourceKind::traction : SourceKind::displacement;
    s.source.center = r.number(*src, "source", "center", true).value();
    s.source.width = r.number(*src, "source", "width", true).value();
    s.source.profile = r.choice(src, "source", "profile", "uniform", kSourceProfiles) == "hann"
                           ? SourceProfile::hann
                           : SourceProfile::uniform;
    const std::string tf =
        r.choice(src, "source", "time_function", "", kTimeFunctions, true);
    TimeFunction& f = s.source.time_function;
    f.amplitude = r.number(*src, "source", "amplitude", true).value();
    // Zero would be a run with nothing in it, and the homogeneity check (the run at the scene's
    // amplitude against one at a fraction of it) would divide by it.
    if (f.amplitude == 0.0) r.fail("source.amplitude", "must not be zero");
    if (tf == "raised_cosine") {
        f.kind = TimeFunctionKind::raised_cosine;
        f.period = r.number(*src, "source", "period", true).value();
        if (src->get("frequency") || src->get("delay"))
            r.fail(src->get("frequency") ? "source.frequency" : "source.delay",
                   "only for time_function = \"ricker\"");
    } else {
        f.kind = TimeFunctionKind::ricker;
        f.frequency = r.number(*src, "source", "frequency", true).value();
        f.delay = r.number(*src, "source", "delay", true).value();
        if (src->get("period")) r.fail("source.period", "only for time_function = \"raised_cosine\"");
    }

    const toml::table* tim = r.table(root, "time", true);
    r.only_keys(*tim, "time", {"end", "courant"});
    if (const toml::node* e = tim->get("end"); e && e->is_string()) {
        if (e->value<std::string>().value() != "auto")
            r.fail("time.end", "expected a number of seconds or \"auto\"");
        s.time.end_auto = true;
    } else {
        s.time.end = r.number(*tim, "time", "end", true).value();
    }
    s.time.courant = r.number_or(tim, "time", "courant", 0.5);

    if (const toml::node* rec = root.get("receivers")) {
        if (!rec->is_array_of_tables())
            r.fail("receivers", "expected an array of tables ([[receivers]])");
        std::set<std::string> names;
        std::size_t idx = 0;
        for (const toml::node& item : *rec->as_array()) {
            const std::string sec = "receivers[" + std::to_string(idx++) + "]";
            const toml::table& t = *item.as_table();
            r.only_keys(t, sec, {"name", "x1", "x3"});
            Receiver rv;
            rv.name = r.string(t, sec, "name", true).value();
            if (rv.name.empty() || rv.name.find('/') != std::string::npos)
                r.fail(sec + ".name", "must be non-empty and contain no '/'");
            if (!names.insert(rv.name).second)
                r.fail(sec + ".name", "duplicate receiver name \"" + rv.name + "\"");
            rv.x1 = r.number(t, sec, "x1", true).value();
            rv.x3 = r.number(t, sec, "x3", true).value();
            s.receivers.push_back(rv);
        }
    }

    if (const toml::table* snap = r.table(root, "snapshots", false)) {
        r.only_keys(*snap, "snapshots", {"times", "spacing"});
        if (const toml::node* tn = snap->get("times")) {
            if (!tn->is_array()) r.fail("snapshots.times", "expected an array of numbers");
            for (const toml::node& x : *tn->as_array()) {
                if (!x.is_number())
                    r.fail("snapshots.times", std::string("expected numbers, got ") + type_name(x));
                s.snapshots.times.push_back(x.value<double>().value());
            }
        }
        s.snapshots.spacing = r.number_or(snap, "snapshots", "spacing", s.snapshots.spacing);
    }

    if (const toml::table* out = r.table(root, "output", false)) {
        r.only_keys(*out, "output", {"energy", "energy_interval", "receiver_interval"});
        s.output.energy = r.boolean(out, "output", "energy").value_or(false);
        s.output.energy_interval = static_cast<int>(
            r.integer(*out, "output", "energy_interval", false).value_or(s.output.energy_interval));
        s.output.receiver_interval = static_cast<int>(
            r.integer(*out, "output", "receiver_interval", false)
                .value_or(s.output.receiver_interval));
    }

    if (const toml::table* m = r.table(root, "mps", false)) {
        r.only_keys(*m, "mps",
                    {"spacing", "re_over_l0", "n0", "rotation", "jitter", "seed", "neighbours",
                     "variant", "boundary", "kinematics", "patch_edge", "stabilisation"});
        s.mps.spacing = r.number_or(m, "mps", "spacing", s.mps.spacing);
        s.mps.re_over_l0 = r.number_or(m, "mps", "re_over_l0", s.mps.re_over_l0);
        s.mps.n0 = r.choice(m, "mps", "n0", s.mps.n0, kMpsN0);
        s.mps.rotation = r.choice(m, "mps", "rotation", s.mps.rotation, kMpsRotations);
        s.mps.jitter = r.number_or(m, "mps", "jitter", s.mps.jitter);
        s.mps.seed = r.integer(*m, "mps", "seed", false).value_or(s.mps.seed);
        s.mps.neighbours =
            r.choice(m, "mps", "neighbours", s.mps.neighbours, kMpsNeighbours);
        if (auto v = r.string(*m, "mps", "variant", false)) s.mps.variant = *v;
        s.mps.boundary = r.choice(m, "mps", "boundary", s.mps.boundary, kMpsBoundaries);
        s.mps.kinematics = r.choice(m, "mps", "kinematics", s.mps.kinematics, kMpsKinematics);
        s.mps.patch_edge = r.choice(m, "mps", "patch_edge", s.mps.patch_edge, kMpsPatchEdges);
        s.mps.stabilisation = r.choice(m, "mps", "stabilisation", s.mps.stabilisation, kMpsStabilisations);
    }
    if (const toml::table* e = r.table(root, "efit", false)) {
        r.only_keys(*e, "efit", {"spacing"});
        s.efit.spacing = r.number_or(e, "efit", "spacing", s.efit.spacing);
    }
    if (const toml::table* fe = r.table(root, "fem", false)) {
        r.only_keys(*fe, "fem", {"cell_size", "degree"});
        s.fem.cell_size = r.number_or(fe, "fem", "cell_size", s.fem.cell_size);
        s.fem.degree =
            static_cast<int>(r.integer(*fe, "fem", "degree", false).value_or(s.fem.degree));
    }

    if (s.time.end_auto) {
        // auto_end_time needs a valid material and receivers: check those first.
        s.time.end = 1.0;  // placeholder that passes the end-time checks below
        const std::vector<double> times = s.snapshots.times;
        s.snapshots.times.clear();
        s.validate(true);
        s.snapshots.times = times;
        s.time.end = auto_end_time(s);
    }
    // Courant above 1 is allowed here; the front end re-validates once --force is known.
    s.validate(true);
    return s;
}

void Scene::validate(bool allow_courant_above_one) const {
    const std::string& L = path;
    require(width > 0.0, L, "domain.width", "must be > 0 (got " + fmt_number(width) + ")");
    require(height > 0.0, L, "domain.height", "must be > 0 (got " + fmt_number(height) + ")");
    const std::string why = material.invalid_reason();
    if (!why.empty()) {
        const std::string key = why.substr(0, why.find(':'));
        throw SceneError(L + ": material." + key + why.substr(why.find(':')));
    }

    require(source.width > 0.0, L, "source.width", "must be > 0 (got " + fmt_number(source.width) + ")");
    require(source.center - 0.5 * source.width >= -1e-12 * width &&
                source.center + 0.5 * source.width <= width * (1 + 1e-12),
            L, "source.center",
            "patch [" + fmt_number(source.center - 0.5 * source.width) + ", " +
                fmt_number(source.center + 0.5 * source.width) + "] lies outside the domain [0, " +
                fmt_number(width) + "]");
    const TimeFunction& f = source.time_function;
    if (f.kind == TimeFunctionKind::raised_cosine)
        require(f.period > 0.0, L, "source.period", "must be > 0 (got " + fmt_number(f.period) + ")");
    else {
        require(f.frequency > 0.0, L, "source.frequency",
                "must be > 0 (got " + fmt_number(f.frequency) + ")");
        require(f.delay >= 0.0, L, "source.delay", "must be >= 0 (got " + fmt_number(f.delay) + ")");
    }

    require(time.end > 0.0, L, "time.end", "must be > 0 (got " + fmt_number(time.end) + ")");
    require(time.courant > 0.0, L, "time.courant",
            "must be in (0, 1] (got " + fmt_number(time.courant) + ")");
    require(time.courant <= 1.0 || allow_courant_above_one, L, "time.courant",
            "must be in (0, 1] (got " + fmt_number(time.courant) + "); --force runs above 1");

    for (std::size_t i = 0; i < receivers.size(); ++i) {
        const Receiver& r = receivers[i];
        const std::string key = "receivers[" + std::to_string(i) + "]";
        require(r.x1 >= 0.0 && r.x1 <= width, L, key + ".x1",
                "receiver \"" + r.name + "\" at x1 = " + fmt_number(r.x1) +
                    " lies outside the domain [0, " + fmt_number(width) + "]");
        require(r.x3 >= 0.0 && r.x3 <= height, L, key + ".x3",
                "receiver \"" + r.name + "\" at x3 = " + fmt_number(r.x3) +
                    " lies outside the domain [0, " + fmt_number(height) + "]");
    }
    for (double t : snapshots.times) {
        require(t >= 0.0, L, "snapshots.times", "must be >= 0 (got " + fmt_number(t) + ")");
        require(t <= time.end * (1 + 1e-12), L, "snapshots.times",
                "snapshot time " + fmt_number(t) + " is past the end time " + fmt_number(time.end));
    }
    require(snapshots.spacing > 0.0, L, "snapshots.spacing",
            "must be > 0 (got " + fmt_number(snapshots.spacing) + ")");
    require(output.energy_interval >= 1, L, "output.energy_interval", "must be >= 1");
    require(output.receiver_interval >= 1, L, "output.receiver_interval", "must be >= 1");

    auto check_spacing = [&](const char* key, double h) {
        require(h > 0.0, L, key, "must be > 0 (got " + fmt_number(h) + ")");
        require(divides(width, h) && divides(height, h), L, key,
                "the domain " + fmt_number(width) + " x " + fmt_number(height) +
                    " is not a whole number of spacings " + fmt_number(h));
    };
    check_spacing("mps.spacing", mps.spacing);
    check_spacing("efit.spacing", efit.spacing);
    check_spacing("fem.cell_size", fem.cell_size);
    require(mps.re_over_l0 >= 1.0 && mps.re_over_l0 <= 8.0, L, "mps.re_over_l0",
            "must be in [1, 8] (got " + fmt_number(mps.re_over_l0) + ")");
    require(mps.jitter >= 0.0 && mps.jitter < 0.5, L, "mps.jitter",
            "must be in [0, 0.5) (got " + fmt_number(mps.jitter) + ")");
    if (std::find(kMpsVariants.begin(), kMpsVariants.end(), mps.variant) == kMpsVariants.end()) {
        std::string known;
        for (const auto& v : kMpsVariants) known += (known.empty() ? "\"" : ", \"") + v + "\"";
        require(false, L, "mps.variant", "\"" + mps.variant + "\" is not one of " + known);
    }
    require(fem.degree >= 1 && fem.degree <= 6, L, "fem.degree",
            "must be in 1..6 (got " + std::to_string(fem.degree) + ")");
}

std::string join_choices(const std::vector<std::string>& values, const char* sep) {
    std::string out;
    for (const auto& v : values) out += (out.empty() ? "" : sep) + v;
    return out;
}

Scene parse_scene_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw SceneError(path + ": cannot open the scene file");
    std::ostringstream buf;
    buf << in.rdbuf();
    if (in.bad()) throw SceneError(path + ": cannot read the scene file");
    return parse_scene_string(buf.str(), path);
}

double auto_end_time(const Scene& scene) {
    const double xs = scene.source.center;
    double latest = 0.0;
    for (const Receiver& r : scene.receivers) {
        const double d1 = r.x1 - xs;
        const double d3 = r.x3;
        const double dist = std::hypot(d1, d3);
        if (dist == 0.0) continue;
        const double psi = std::atan2(d3, d1);
        latest = std::max(latest, dist / scene.material.ray_group_speed(psi, Mode::qS));
    }
    const TimeFunction& f = scene.source.time_function;
    const double duration = f.support_end();
    return latest + duration + 4.0 * (f.kind == TimeFunctionKind::raised_cosine ? f.period
                                                                                  : 1.0 / f.frequency);
}

}  // namespace wave
