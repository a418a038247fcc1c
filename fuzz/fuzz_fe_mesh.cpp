// libFuzzer target for the finite-element mesh readers (Abaqus .inp, Gmsh .msh, FEBio .feb).
// The first byte chooses the reader; the rest is the file.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hexmap/core/errors.h"
#include "hexmap/io/fe_import.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    if (size == 0)
        return 0;
    const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
    try {
        hexmap::HexMesh m;
        switch (data[0] % 3) {
        case 0: m = hexmap::io::parse_abaqus(bytes, "fuzz.inp"); break;
        case 1: m = hexmap::io::parse_gmsh(bytes, "fuzz.msh"); break;
        default: m = hexmap::io::parse_febio(bytes, "fuzz.feb"); break;
        }
        // A mesh that parses must be usable: an element, indices in range, finite points,
        // a block id per element or none.
        if (m.elements.empty())
            __builtin_trap();
        for (const hexmap::Hex& h : m.elements)
            for (int v : h)
                if (v < 0 || static_cast<std::size_t>(v) >= m.points.size())
                    __builtin_trap();
        for (const hexmap::Vec3& p : m.points)
            if (!p.allFinite())
                __builtin_trap();
        if (!m.block_of.empty() && m.block_of.size() != m.elements.size())
            __builtin_trap();
        for (int b : m.block_of)
            if (b < 0)
                __builtin_trap();
    } catch (const hexmap::IoError&) {
    }
    return 0;
}
