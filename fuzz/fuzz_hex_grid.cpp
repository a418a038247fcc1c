// libFuzzer target for the legacy VTK hex-grid reader.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    try {
        const hexmap::io::HexGrid g = hexmap::io::parse_legacy_hex_grid(bytes, "fuzz");
        // A grid that parses must be usable: indices in range, finite points, full arrays.
        if (g.cells.empty())
            __builtin_trap();
        for (const hexmap::Hex& h : g.cells)
            for (int v : h)
                if (v < 0 || static_cast<std::size_t>(v) >= g.points.size())
                    __builtin_trap();
        for (const hexmap::Vec3& p : g.points)
            if (!p.allFinite())
                __builtin_trap();
        for (const hexmap::io::CellArray& a : g.cell_data)
            if (a.components < 1 || a.values.size() != g.cells.size() * static_cast<std::size_t>(a.components))
                __builtin_trap();
    } catch (const hexmap::IoError&) {
    }
    return 0;
}
