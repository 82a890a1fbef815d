#include "wave/results.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "wave/scene.hpp"
#include "wave/standard_attributes.hpp"
#include "wave/version.hpp"

namespace wave {

namespace fs = std::filesystem;

const char* suite_version() { return WAVE_SUITE_VERSION; }

void Results::set(const std::string& key, AttributeValue value) {
    for (auto& [k, v] : attributes)
        if (k == key) {
            v = std::move(value);
            return;
        }
    attributes.emplace_back(key, std::move(value));
}

namespace {

// RAII for HDF5 handles: every id is closed on every path, including exceptions.
class H5Id {
public:
    H5Id(hid_t id, herr_t (*close)(hid_t), const char* what) : id_(id), close_(close) {
        if (id_ < 0) throw std::runtime_error(std::string("HDF5: cannot create ") + what);
    }
    H5Id(const H5Id&) = delete;
    H5Id& operator=(const H5Id&) = delete;
    ~H5Id() { close_(id_); }
    operator hid_t() const { return id_; }

private:
    hid_t id_;
    herr_t (*close_)(hid_t);
};

void check(herr_t status, const std::string& what) {
    if (status < 0) throw std::runtime_error("HDF5: cannot write " + what);
}

void write_attribute(hid_t obj, const std::string& name, const AttributeValue& value) {
    H5Id space(H5Screate(H5S_SCALAR), H5Sclose, "dataspace");
    if (const double* d = std::get_if<double>(&value)) {
        H5Id a(H5Acreate2(obj, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT),
               H5Aclose, name.c_str());
        check(H5Awrite(a, H5T_NATIVE_DOUBLE, d), name);
    } else if (const std::int64_t* i = std::get_if<std::int64_t>(&value)) {
        H5Id a(H5Acreate2(obj, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT),
               H5Aclose, name.c_str());
        check(H5Awrite(a, H5T_NATIVE_INT64, i), name);
    } else {
        // Variable-length UTF-8: h5py reads it as str, h5dump prints it.
        H5Id type(H5Tcopy(H5T_C_S1), H5Tclose, "string type");
        check(H5Tset_size(type, H5T_VARIABLE), name);
        check(H5Tset_cset(type, H5T_CSET_UTF8), name);
        H5Id a(H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
               name.c_str());
        const char* p = std::get<std::string>(value).c_str();
        check(H5Awrite(a, type, &p), name);
    }
}

void write_dataset(hid_t parent, const std::string& name, const std::vector<double>& data,
                   std::vector<hsize_t> dims) {
    hsize_t count = 1;
    for (hsize_t d : dims) count *= d;
    if (count != data.size())
        throw std::logic_error("results: dataset " + name + " has the wrong size");
    H5Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose,
               "dataspace");
    H5Id ds(H5Dcreate2(parent, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT,
                       H5P_DEFAULT),
            H5Dclose, name.c_str());
    if (count > 0) check(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), name);
}

hid_t make_group(hid_t parent, const std::string& name) {
    return H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
}

// The whole HDF5 file, built in memory. Why HDF5 no longer writes the file itself: when the disk
// fills (or a quota or RLIMIT_FSIZE is reached) HDF5 1.10 fails inside H5Fflush, and the H5Fclose
// that must follow (H5Id's destructor) fails too, half way: it releases the file's shared
// structure but leaves the file id registered. HDF5's own atexit handler (H5_term_library ->
// H5F_term_package -> H5I_clear_type -> H5F__close_cb) then closes that id a second time and
// reads f->shared->fc_degree through the released structure (valgrind: invalid read at 0x558 in
// H5F__close_cb): the segmentation fault every solver died of (exit 139) after its "cannot write"
// line. A file whose flush failed cannot be closed safely. With the core driver and no backing
// store no HDF5 call touches the disk, so none fails for the disk's sake; write_file does the I/O.
std::vector<unsigned char> h5_image(const std::string& name, const Scene& scene, const Results& r) {
    H5Id fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "file access property list");
    check(H5Pset_fapl_core(fapl, std::size_t{1} << 20, /*backing_store=*/0), "the in-memory driver");
    H5Id file(H5Fcreate(name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose, name.c_str());
    write_attribute(file, "method", r.method);
    write_attribute(file, "scene", scene.name);
    write_attribute(file, "scene_toml", scene.text);
    write_attribute(file, "version", std::string(suite_version()));
    for (const auto& [k, v] : r.attributes) write_attribute(file, k, v);

    {
        H5Id rec(make_group(file, "receivers"), H5Gclose, "/receivers");
        for (const ReceiverTrace& tr : r.receivers) {
            H5Id g(make_group(rec, tr.name), H5Gclose, tr.name.c_str());
            const hsize_t n = tr.t.size();
            write_dataset(g, "t", tr.t, {n});
            write_dataset(g, "u1", tr.u1, {n});
            write_dataset(g, "u3", tr.u3, {n});
        }
    }
    if (!r.snapshots.empty()) {
        H5Id snap(make_group(file, "snapshots"), H5Gclose, "/snapshots");
        const hsize_t n1 = r.snapshot_x1.size(), n3 = r.snapshot_x3.size();
        write_dataset(snap, "x1", r.snapshot_x1, {n1});
        write_dataset(snap, "x3", r.snapshot_x3, {n3});
        for (std::size_t k = 0; k < r.snapshots.size(); ++k) {
            H5Id g(make_group(snap, std::to_string(k)), H5Gclose, "snapshot group");
            write_attribute(g, "t", r.snapshots[k].t);
            write_dataset(g, "u1", r.snapshots[k].u1, {n3, n1});
            write_dataset(g, "u3", r.snapshots[k].u3, {n3, n1});
        }
    }
    if (!r.energy.t.empty()) {
        H5Id en(make_group(file, "energy"), H5Gclose, "/energy");
        const hsize_t n = r.energy.t.size();
        write_dataset(en, "t", r.energy.t, {n});
        write_dataset(en, "kinetic", r.energy.kinetic, {n});
        write_dataset(en, "strain", r.energy.strain, {n});
    }
    check(H5Fflush(file, H5F_SCOPE_GLOBAL), name);
    const ssize_t size = H5Fget_file_image(file, nullptr, 0);
    if (size <= 0) throw std::runtime_error("HDF5: cannot build the image of " + name);
    std::vector<unsigned char> image(static_cast<std::size_t>(size));
    if (H5Fget_file_image(file, image.data(), image.size()) != size)
        throw std::runtime_error("HDF5: cannot build the image of " + name);
    return image;
}

// `size` bytes to a new file `tmp`, every call checked (short writes and EINTR retried), then
// fsync: a disk that fills, a quota, a file-size limit (EFBIG with SIGXFSZ ignored) or an I/O error
// surface here as ResultsWriteError naming `shown` (the file the user asked for) and the cause.
void write_file(const std::string& tmp, const std::string& shown, const void* data, std::size_t size) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) throw ResultsWriteError(shown, std::strerror(errno));
    const auto fail = [&](int err) {
        ::close(fd);
        throw ResultsWriteError(shown, std::strerror(err));
    };
    const char* p = static_cast<const char*>(data);
    std::size_t left = size;
    while (left > 0) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) fail(errno);
        if (n == 0) fail(EIO);
        p += n;
        left -= static_cast<std::size_t>(n);
    }
    // Delayed allocation (ext4, XFS, NFS) reports a full disk or an I/O error only here or at close.
    if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) fail(errno);
    if (::close(fd) != 0) throw ResultsWriteError(shown, std::strerror(errno));
}

std::string xdmf_text(const std::string& h5_name, const Results& r) {
    const std::size_t n1 = r.snapshot_x1.size(), n3 = r.snapshot_x3.size();
    std::ostringstream x;
    x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
      << "  <Grid Name=\"snapshots\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (std::size_t k = 0; k < r.snapshots.size(); ++k) {
        x << "   <Grid Name=\"" << k << "\" GridType=\"Uniform\">\n"
          << "    <Time Value=\"" << r.snapshots[k].t << "\"/>\n"
          << "    <Topology TopologyType=\"2DRectMesh\" Dimensions=\"" << n3 << " " << n1 << "\"/>\n"
          << "    <Geometry GeometryType=\"VXVY\">\n"
          << "     <DataItem Dimensions=\"" << n1 << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
          << h5_name << ":/snapshots/x1</DataItem>\n"
          << "     <DataItem Dimensions=\"" << n3 << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
          << h5_name << ":/snapshots/x3</DataItem>\n"
          << "    </Geometry>\n";
        for (const char* f : {"u1", "u3"})
            x << "    <Attribute Name=\"" << f << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
              << "     <DataItem Dimensions=\"" << n3 << " " << n1
              << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5_name
              << ":/snapshots/" << k << "/" << f << "</DataItem>\n    </Attribute>\n";
        x << "   </Grid>\n";
    }
    x << "  </Grid>\n </Domain>\n</Xdmf>\n";
    return x.str();
}

void rename_into_place(const std::string& from, const std::string& to) {
    std::error_code ec;
    fs::rename(from, to, ec);
    if (ec) throw ResultsWriteError(to, ec.message());
}

}  // namespace

void write_results(const std::string& path, const Scene& scene, const Results& r) {
    // Every standard attribute the writer does not add itself, with its declared type.
    for (const StandardAttribute& a : standard_attributes) {
        if (a.set_by == "writer") continue;
        const auto it = std::find_if(r.attributes.begin(), r.attributes.end(),
                                     [&](const auto& kv) { return kv.first == a.name; });
        if (it == r.attributes.end())
            throw std::logic_error("results: standard attribute '" + std::string(a.name) + "' not set");
        const bool typed = a.type == "float"  ? std::holds_alternative<double>(it->second)
                           : a.type == "int" ? std::holds_alternative<std::int64_t>(it->second)
                                             : std::holds_alternative<std::string>(it->second);
        if (!typed)
            throw std::logic_error("results: standard attribute '" + std::string(a.name) + "' is not of type " +
                                   std::string(a.type));
    }
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // our own messages, not HDF5's stack dumps
    const std::string tmp = path + ".tmp" + std::to_string(::getpid());
    const fs::path final_path(path);
    const bool with_xdmf = !r.snapshots.empty();
    const std::string xdmf = fs::path(path).replace_extension(".xdmf").string();
    const std::string xdmf_tmp = xdmf + ".tmp" + std::to_string(::getpid());
    const std::vector<unsigned char> image = h5_image(tmp, scene, r);
    bool xdmf_placed = false;
    try {
        write_file(tmp, path, image.data(), image.size());
        if (with_xdmf) {
            const std::string text = xdmf_text(final_path.filename().string(), r);
            write_file(xdmf_tmp, xdmf, text.data(), text.size());
            rename_into_place(xdmf_tmp, xdmf);
            xdmf_placed = true;
        }
        rename_into_place(tmp, path);  // last: the results file appears only when all is written
    } catch (...) {
        std::error_code ec;
        fs::remove(tmp, ec);
        fs::remove(xdmf_tmp, ec);
        if (xdmf_placed) fs::remove(xdmf, ec);
        throw;
    }
}

void check_output_writable(const std::string& path) {
    if (path.empty()) throw std::runtime_error("-o: no output path given");
    const fs::path p(path);
    if (fs::is_directory(p)) throw std::runtime_error("-o: " + path + " is a directory");
    const std::string probe = path + ".tmp" + std::to_string(::getpid());
    std::FILE* f = std::fopen(probe.c_str(), "wb");
    if (!f) throw std::runtime_error("-o: cannot write " + path);
    std::fclose(f);
    std::remove(probe.c_str());
}

}  // namespace wave
