#pragma once
// Paths of test data: the bundled example in the repo, and real bones in ../shared (skipped with
// a message when ../shared is absent).
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace hexmap::test {

inline std::filesystem::path example_dir() { return std::filesystem::path(HEXMAP_SOURCE_DIR) / "examples/phalanx"; }

/// ../shared beside the source tree, or $HEXMAP_SHARED_DIR when set.
inline std::filesystem::path shared_anatomy()
{
    const char* env = std::getenv("HEXMAP_SHARED_DIR");
    return std::filesystem::path(env && *env ? env : HEXMAP_SHARED_DIR) / "data/anatomy";
}

/// Path of a file under ../shared/data/anatomy, or empty when it is absent.
inline std::filesystem::path shared_file(const std::string& rel)
{
    auto p = shared_anatomy() / rel;
    return std::filesystem::exists(p) ? p : std::filesystem::path();
}

} // namespace hexmap::test

/// Skips the current test (with a message) when a ../shared file is missing.
#define HEXMAP_REQUIRE_SHARED(var, rel)                                                            \
    const std::filesystem::path var = ::hexmap::test::shared_file(rel);                            \
    if (var.empty())                                                                               \
        GTEST_SKIP() << (::hexmap::test::shared_anatomy() / (rel)).string()                             \
                     << " is not on this machine (set HEXMAP_SHARED_DIR): skipped";
