// The checkpoint file (wave/checkpoint.hpp): what is written is read back bit for bit, and a
// truncated, altered or foreign file is refused, never half-read. Tier: kernel identity (exact).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "wave/checkpoint.hpp"

namespace fs = std::filesystem;

namespace {

std::string temp_path(const std::string& name) {
    return (fs::temp_directory_path() / (name + std::to_string(::getpid()))).string();
}

void write_file(const std::string& path, const std::vector<unsigned char>& bytes) {
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                static_cast<std::streamsize>(bytes.size()));
}

std::vector<unsigned char> sample_bytes() {
    wave::StateWriter w;
    w.text("id.scene", "name = \"x\"\n");
    w.f64("field", std::vector<double>{1.0, -0.0, std::numeric_limits<double>::denorm_min(), 1e300, std::nan("")});
    w.i64("step", std::int64_t{123456789012});
    w.f64("empty", std::vector<double>{});
    return w.bytes();
}

}  // namespace

TEST(Checkpoint, WhatIsWrittenIsReadBackBitForBit) {
    const std::string path = temp_path("ckpt_roundtrip");
    const std::string tmp = wave::write_checkpoint_temporary(path, sample_bytes());
    wave::commit_checkpoint(tmp, path);
    EXPECT_FALSE(fs::exists(tmp));
    const wave::StateReader r(path);
    EXPECT_EQ(r.text("id.scene"), "name = \"x\"\n");
    EXPECT_EQ(r.i64_scalar("step"), 123456789012);
    const std::vector<double> f = r.f64("field");
    ASSERT_EQ(f.size(), 5u);
    EXPECT_EQ(f[0], 1.0);
    EXPECT_TRUE(std::signbit(f[1]));
    EXPECT_EQ(f[2], std::numeric_limits<double>::denorm_min());
    EXPECT_EQ(f[3], 1e300);
    EXPECT_TRUE(std::isnan(f[4]));
    EXPECT_TRUE(r.f64("empty").empty());
    std::vector<double> wrong(4);
    EXPECT_THROW(r.f64_into("field", wrong), wave::CheckpointError);  // another size: refused
    EXPECT_THROW((void)r.text("missing"), wave::CheckpointError);
    EXPECT_THROW((void)r.f64("step"), wave::CheckpointError);  // another kind
    fs::remove(path);
}

TEST(Checkpoint, TruncatedAlteredOrForeignFilesAreRefused) {
    const std::vector<unsigned char> good = sample_bytes();
    const std::string path = temp_path("ckpt_bad");
    for (std::size_t cut : {std::size_t{0}, std::size_t{5}, good.size() / 2, good.size() - 1}) {
        write_file(path, std::vector<unsigned char>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(cut)));
        EXPECT_THROW(wave::StateReader{path}, wave::CheckpointError) << "truncated to " << cut;
    }
    for (std::size_t at : {std::size_t{9}, good.size() / 2, good.size() - 3}) {
        std::vector<unsigned char> bad = good;
        bad[at] ^= 0x10;
        write_file(path, bad);
        EXPECT_THROW(wave::StateReader{path}, wave::CheckpointError) << "byte " << at << " flipped";
    }
    write_file(path, std::vector<unsigned char>(100, 'x'));
    EXPECT_THROW(wave::StateReader{path}, wave::CheckpointError);
    EXPECT_THROW(wave::StateReader{path + ".none"}, wave::CheckpointError);
    fs::remove(path);
}

TEST(Checkpoint, PartsOfADistributedRunAreNamedByRank) {
    EXPECT_EQ(wave::checkpoint_part_path("run.ckpt", 0), "run.ckpt");
    EXPECT_EQ(wave::checkpoint_part_path("run.ckpt", 3), "run.ckpt.rank3");
}
