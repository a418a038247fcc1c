#include "hexmap/algorithms/quality/connectivity_hash.h"

#include <cstdint>
#include <cstdio>

namespace hexmap {

namespace {

struct Fnv1a64 {
    std::uint64_t h = 14695981039346656037ull;
    void add(std::uint64_t v)
    {
        for (int b = 0; b < 8; ++b) {
            h ^= (v >> (8 * b)) & 0xffu;
            h *= 1099511628211ull;
        }
    }
};

} // namespace

std::string connectivity_hash(const HexMesh& mesh)
{
    Fnv1a64 f;
    f.add(mesh.points.size());
    f.add(mesh.elements.size());
    for (const Hex& e : mesh.elements)
        for (int id : e)
            f.add(static_cast<std::uint64_t>(static_cast<std::int64_t>(id)));
    char out[32];
    std::snprintf(out, sizeof out, "fnv1a64:%016llx", static_cast<unsigned long long>(f.h));
    return out;
}

} // namespace hexmap
