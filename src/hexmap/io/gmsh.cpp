#include <string>

#include "hexmap/io/atomic_file.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/fe_export_detail.h"

namespace hexmap::io {

namespace {

/// Gmsh element type of the 8-node hexahedron; its node order is VTK's (corners (u, v, w) =
/// (0,0,0), (1,0,0), (1,1,0), (0,1,0), then the same at w = 1).
constexpr int gmsh_hexahedron = 5;

std::string gmsh_text(const HexMesh& mesh, const FeExportOptions& options)
{
    std::string out;
    out.reserve(256 + mesh.points.size() * 72 + mesh.elements.size() * 80);
    out += "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n";

    const auto blocks = fe_detail::block_ids(mesh);
    out += "$PhysicalNames\n";
    if (blocks.empty()) {
        out += "1\n3 1 \"" + options.part_name + "\"\n";
    } else {
        out += std::to_string(blocks.size()) + "\n";
        for (int b : blocks)
            out += "3 " + std::to_string(static_cast<long long>(b) + 1) + " \"BLOCK_" + std::to_string(b) + "\"\n";
    }
    out += "$EndPhysicalNames\n";

    out += "$Nodes\n" + std::to_string(mesh.points.size()) + "\n";
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        out += std::to_string(i + 1);
        for (int k = 0; k < 3; ++k) {
            out += ' ';
            fe_detail::append_real(out, mesh.points[i][k]);
        }
        out += '\n';
    }
    out += "$EndNodes\n";

    out += "$Elements\n" + std::to_string(mesh.elements.size()) + "\n";
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        const std::string tag =
            std::to_string(mesh.block_of.empty() ? 1LL : static_cast<long long>(mesh.block_of[e]) + 1);
        out += std::to_string(e + 1) + ' ' + std::to_string(gmsh_hexahedron) + " 2 " + tag + ' ' + tag;
        for (int v : mesh.elements[e]) {
            out += ' ';
            out += std::to_string(static_cast<long long>(v) + 1);
        }
        out += '\n';
    }
    out += "$EndElements\n";
    return out;
}

} // namespace

void write_gmsh(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options)
{
    fe_detail::export_text(path, mesh, options, gmsh_text);
}

} // namespace hexmap::io
