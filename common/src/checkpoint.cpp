#include "wave/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

namespace wave {

namespace {

constexpr char kMagic[8] = {'W', 'A', 'V', 'E', 'C', 'K', 'P', 'T'};
constexpr std::uint32_t kFormat = 1;

std::uint64_t fnv1a(const unsigned char* p, std::size_t n) {
    std::uint64_t h = 1469598103934665603ull;
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}

template <class T>
void append(std::vector<unsigned char>& b, const T& v) {
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    b.insert(b.end(), p, p + sizeof(T));
}

template <class T>
T load(const std::vector<unsigned char>& b, std::size_t at) {
    T v;
    std::memcpy(&v, b.data() + at, sizeof(T));
    return v;
}

std::string cause() { return std::strerror(errno); }

}  // namespace

Preempted::Preempted(std::int64_t s, std::int64_t n, std::string p)
    : std::runtime_error("stopped at step " + std::to_string(s) + " of " + std::to_string(n)),
      step(s), n_steps(n), path(std::move(p)) {}

void StateWriter::record(const std::string& name, unsigned char kind, std::uint64_t count, const void* data,
                         std::size_t size) {
    append(buf_, static_cast<std::uint32_t>(name.size()));
    buf_.insert(buf_.end(), name.begin(), name.end());
    buf_.push_back(kind);
    append(buf_, count);
    const auto* p = static_cast<const unsigned char*>(data);
    buf_.insert(buf_.end(), p, p + size);
}

void StateWriter::text(const std::string& name, const std::string& value) {
    record(name, 0, value.size(), value.data(), value.size());
}
void StateWriter::f64(const std::string& name, std::span<const double> v) {
    record(name, 1, v.size(), v.data(), v.size_bytes());
}
void StateWriter::i64(const std::string& name, std::span<const std::int64_t> v) {
    record(name, 2, v.size(), v.data(), v.size_bytes());
}

std::vector<unsigned char> StateWriter::bytes() const {
    const std::size_t head = sizeof kMagic + sizeof kFormat, body = head + buf_.size();
    std::vector<unsigned char> out(body + sizeof(std::uint64_t));
    std::memcpy(out.data(), kMagic, sizeof kMagic);
    std::memcpy(out.data() + sizeof kMagic, &kFormat, sizeof kFormat);
    if (!buf_.empty()) std::memcpy(out.data() + head, buf_.data(), buf_.size());
    const std::uint64_t hash = fnv1a(out.data(), body);
    std::memcpy(out.data() + body, &hash, sizeof hash);
    return out;
}

StateReader::StateReader(const std::string& path) : path_(path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw CheckpointError("--restart: cannot read " + path + ": " + cause());
    data_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    const std::size_t head = sizeof kMagic + sizeof(std::uint32_t);
    if (data_.size() < head + sizeof(std::uint64_t) || std::memcmp(data_.data(), kMagic, sizeof kMagic) != 0)
        throw CheckpointError("--restart: " + path + " is not a checkpoint of these solvers");
    const std::size_t body_end = data_.size() - sizeof(std::uint64_t);
    if (fnv1a(data_.data(), body_end) != load<std::uint64_t>(data_, body_end))
        throw CheckpointError("--restart: " + path + " is damaged (truncated or altered: its hash does not match)");
    if (load<std::uint32_t>(data_, sizeof kMagic) != kFormat)
        throw CheckpointError("--restart: " + path + " has checkpoint format " +
                              std::to_string(load<std::uint32_t>(data_, sizeof kMagic)) + ", these solvers read " +
                              std::to_string(kFormat));
    std::size_t at = head;
    while (at < body_end) {
        const auto len = load<std::uint32_t>(data_, at);
        at += sizeof(std::uint32_t);
        std::string name(reinterpret_cast<const char*>(data_.data() + at), len);
        at += len;
        const unsigned char kind = data_[at++];
        const auto count = load<std::uint64_t>(data_, at);
        at += sizeof(std::uint64_t);
        const std::size_t width = kind == 0 ? 1 : 8;
        records_[name] = {kind, count, at};
        at += width * count;
    }
    if (at != body_end) throw CheckpointError("--restart: " + path + " is damaged (its records overrun the file)");
}

const StateReader::Record& StateReader::find(const std::string& name, unsigned char kind) const {
    const auto it = records_.find(name);
    if (it == records_.end() || it->second.kind != kind)
        throw CheckpointError("--restart: " + path_ + " has no '" + name + "' (a checkpoint of another kind of run)");
    return it->second;
}

std::string StateReader::text(const std::string& name) const {
    const Record& r = find(name, 0);
    return {reinterpret_cast<const char*>(data_.data() + r.offset), r.count};
}

std::vector<double> StateReader::f64(const std::string& name) const {
    const Record& r = find(name, 1);
    std::vector<double> v(r.count);
    if (r.count) std::memcpy(v.data(), data_.data() + r.offset, 8 * r.count);
    return v;
}

std::vector<std::int64_t> StateReader::i64(const std::string& name) const {
    const Record& r = find(name, 2);
    std::vector<std::int64_t> v(r.count);
    if (r.count) std::memcpy(v.data(), data_.data() + r.offset, 8 * r.count);
    return v;
}

void StateReader::f64_into(const std::string& name, std::span<double> out) const {
    const Record& r = find(name, 1);
    if (r.count != out.size())
        throw CheckpointError("--restart: " + path_ + ": '" + name + "' holds " + std::to_string(r.count) +
                              " values, this run has " + std::to_string(out.size()));
    if (r.count) std::memcpy(out.data(), data_.data() + r.offset, 8 * r.count);
}

double StateReader::f64_scalar(const std::string& name) const {
    double v = 0.0;
    f64_into(name, std::span(&v, 1));
    return v;
}

std::int64_t StateReader::i64_scalar(const std::string& name) const {
    const auto v = i64(name);
    if (v.size() != 1) throw CheckpointError("--restart: " + path_ + ": '" + name + "' is not one value");
    return v[0];
}

std::string checkpoint_part_path(const std::string& path, int rank) {
    return rank == 0 ? path : path + ".rank" + std::to_string(rank);
}

std::string write_checkpoint_temporary(const std::string& path, const std::vector<unsigned char>& bytes) {
    const std::string tmp = path + ".tmp" + std::to_string(::getpid());
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw std::runtime_error("cannot write checkpoint " + path + ": " + cause());
    std::size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const std::string why = n < 0 ? cause() : "short write";
            ::close(fd);
            ::unlink(tmp.c_str());
            throw std::runtime_error("cannot write checkpoint " + path + ": " + why);
        }
        done += static_cast<std::size_t>(n);
    }
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
        const std::string why = cause();
        ::unlink(tmp.c_str());
        throw std::runtime_error("cannot write checkpoint " + path + ": " + why);
    }
    return tmp;
}

void commit_checkpoint(const std::string& temporary, const std::string& path) {
    if (::rename(temporary.c_str(), path.c_str()) != 0) {
        const std::string why = cause();
        ::unlink(temporary.c_str());
        throw std::runtime_error("cannot write checkpoint " + path + ": " + why);
    }
    const auto slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        (void)::fsync(fd);
        ::close(fd);
    }
}

}  // namespace wave
