// NumPy .npy writer: header bytes, data, and numpy.load when Python with numpy is present.
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "hexmap/core/errors.h"
#include "hexmap/io/npy.h"

namespace hexmap {
namespace {

namespace fs = std::filesystem;

std::string bytes_of(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

bool numpy_available() { return std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0; }

class NpyTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        dir_ = fs::temp_directory_path() /
               ("hexmap_npy_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

TEST_F(NpyTest, HeaderAndDataFollowTheFormat)
{
    const fs::path p = dir_ / "a.npy";
    const std::vector<double> v = {0.5, -1, 2, 3.25, 4, 5};
    io::write_npy(p, v, {2, 3});
    const std::string b = bytes_of(p);
    ASSERT_GE(b.size(), 10u);
    EXPECT_EQ(b.substr(0, 6), std::string("\x93NUMPY", 6));
    EXPECT_EQ(b[6], 1);
    EXPECT_EQ(b[7], 0);
    const std::size_t header_len = static_cast<unsigned char>(b[8]) + 256u * static_cast<unsigned char>(b[9]);
    const std::size_t data_start = 10 + header_len;
    EXPECT_EQ(data_start % 64, 0u);
    const std::string header = b.substr(10, header_len);
    EXPECT_EQ(header.find("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }"), 0u) << header;
    EXPECT_EQ(header.back(), '\n');
    ASSERT_EQ(b.size(), data_start + 6 * 8);
    std::vector<double> back(6);
    std::memcpy(back.data(), b.data() + data_start, 48);
    EXPECT_EQ(back, v);
}

TEST_F(NpyTest, OneDimensionalShapeHasATrailingComma)
{
    const fs::path p = dir_ / "b.npy";
    io::write_npy(p, {1, 2, 3}, {3});
    EXPECT_NE(bytes_of(p).find("'shape': (3,), }"), std::string::npos);
}

TEST_F(NpyTest, RefusesACountUnlikeTheShapeAndLeavesNoFile)
{
    const fs::path p = dir_ / "c.npy";
    EXPECT_THROW(io::write_npy(p, {1, 2, 3}, {2, 2}), InvalidInput);
    EXPECT_FALSE(fs::exists(p));
    EXPECT_THROW(io::write_npy(dir_ / "no_such_dir" / "d.npy", {1}, {1}), IoError);
}

TEST_F(NpyTest, NumpyLoadsWhatIsWritten)
{
    if (!numpy_available())
        GTEST_SKIP() << "/usr/bin/python3 with numpy is not on this machine: skipped (the header test checks the bytes)";
    const fs::path p = dir_ / "e.npy";
    std::vector<double> v(2 * 4 * 3);
    for (std::size_t i = 0; i < v.size(); ++i)
        v[i] = 0.5 * static_cast<double>(i) - 3;
    io::write_npy(p, v, {2, 4, 3});
    const std::string check = "/usr/bin/python3 -c \"import numpy as np; a = np.load('" + p.string() +
                              "'); assert a.shape == (2, 4, 3), a.shape; assert a.dtype == np.float64; "
                              "assert a[1, 2, 1] == 0.5 * (12 + 6 + 1) - 3, a[1, 2, 1]; "
                              "assert (a.ravel() == 0.5 * np.arange(24) - 3).all()\"";
    EXPECT_EQ(std::system(check.c_str()), 0);
}

} // namespace
} // namespace hexmap
