// libFuzzer target for the surface readers: the first byte chooses the format
// (0 STL, 1 OBJ, 2 PLY, 3 legacy VTK), the rest is the file contents.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    if (size < 1)
        return 0;
    static constexpr std::string_view formats[] = {"stl", "obj", "ply", "vtk"};
    const std::string_view format = formats[data[0] % 4];
    const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
    try {
        const hexmap::TriangleSurface s = hexmap::io::parse_surface(bytes, format, "fuzz");
        // A surface that parses must be usable: every index in range, every point finite.
        if (s.triangles.empty())
            __builtin_trap();
        for (const hexmap::Tri& t : s.triangles)
            for (int v : t)
                if (v < 0 || static_cast<std::size_t>(v) >= s.points.size())
                    __builtin_trap();
        for (const hexmap::Vec3& p : s.points)
            if (!p.allFinite())
                __builtin_trap();
    } catch (const hexmap::IoError&) {
    }
    return 0;
}
