// Shared by the FEM test suites: MPI for in-process runs, and reading results files.
#pragma once

#include <hdf5.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace wave::fem_test {

// Reads a float64 dataset or a numeric root attribute of a results file. A root attribute that is
// missing or unreadable throws std::runtime_error naming it and the file (a test failure: gtest
// reports the exception), never a value that a comparison could mistake for data.
struct ResultsFile {
    explicit ResultsFile(const std::string& path)
        : id(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)), file(path) {}
    ~ResultsFile() {
        if (id >= 0) H5Fclose(id);
    }
    ResultsFile(const ResultsFile&) = delete;
    ResultsFile& operator=(const ResultsFile&) = delete;
    [[nodiscard]] bool ok() const { return id >= 0; }

    [[nodiscard]] std::vector<double> dataset(const std::string& path) const {
        std::vector<double> v;
        const hid_t d = H5Dopen2(id, path.c_str(), H5P_DEFAULT);
        if (d < 0) return v;
        const hid_t s = H5Dget_space(d);
        v.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s)));
        H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
        H5Sclose(s);
        H5Dclose(d);
        return v;
    }
    [[nodiscard]] double attribute(const std::string& name) const {
        if (id < 0) throw std::runtime_error("cannot open results file " + file + " to read attribute " + name);
        if (H5Aexists(id, name.c_str()) <= 0)
            throw std::runtime_error("results file " + file + " has no root attribute " + name);
        double v = 0.0;
        const hid_t a = H5Aopen(id, name.c_str(), H5P_DEFAULT);
        const herr_t status = a < 0 ? -1 : H5Aread(a, H5T_NATIVE_DOUBLE, &v);
        if (a >= 0) H5Aclose(a);
        if (status < 0) throw std::runtime_error("results file " + file + ": cannot read attribute " + name + " as a number");
        return v;
    }
    // A variable-length string root attribute (as the results writer stores them); throws like
    // attribute() when it is missing.
    [[nodiscard]] std::string string_attribute(const std::string& name) const {
        if (id < 0 || H5Aexists(id, name.c_str()) <= 0)
            throw std::runtime_error("results file " + file + " has no root attribute " + name);
        const hid_t a = H5Aopen(id, name.c_str(), H5P_DEFAULT);
        const hid_t type = H5Tcopy(H5T_C_S1);
        H5Tset_size(type, H5T_VARIABLE);
        H5Tset_cset(type, H5T_CSET_UTF8);  // as written: HDF5 converts no ASCII <-> UTF-8
        char* text = nullptr;
        const herr_t status = a < 0 ? -1 : H5Aread(a, type, &text);
        std::string out = status >= 0 && text ? text : "";
        if (text) H5free_memory(text);
        H5Tclose(type);
        if (a >= 0) H5Aclose(a);
        if (status < 0) throw std::runtime_error("results file " + file + ": cannot read attribute " + name + " as a string");
        return out;
    }
    hid_t id;
    std::string file;
};

}  // namespace wave::fem_test
