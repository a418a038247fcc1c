#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include "hexmap/io/atomic_file.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/fe_export_detail.h"

namespace hexmap::io {

namespace {

/// Gmsh element types: 8-node hexahedron (node order VTK's: corners (u, v, w) = (0,0,0),
/// (1,0,0), (1,1,0), (0,1,0), then the same at w = 1), 20-node hexahedron, 4- and 8-node
/// quadrangles, 1-node point.
constexpr int gmsh_hexahedron = 5;
constexpr int gmsh_hexahedron20 = 17;
constexpr int gmsh_quadrangle = 3;
constexpr int gmsh_quadrangle8 = 16;
constexpr int gmsh_point = 15;

/// Gmsh's 20-node hexahedron after its corners takes the edges 0-1, 0-3, 0-4, 1-2, 1-5, 2-3,
/// 2-6, 3-7, 4-5, 4-7, 5-6, 6-7 (Gmsh reference manual, node ordering); entry k is the position
/// of that edge in fe_detail::element_nodes (VTK's quadratic order 0-1, 1-2, 2-3, 3-0, 4-5, 5-6,
/// 6-7, 7-4, 0-4, 1-5, 2-6, 3-7).
constexpr std::array<int, 12> gmsh_edge_from_vtk{0, 3, 8, 1, 9, 2, 10, 11, 4, 7, 5, 6};

void append_element(std::string& out, std::size_t id, int type, long long tag, const std::vector<int>& nodes)
{
    const std::string t = std::to_string(tag);
    out += std::to_string(id) + ' ' + std::to_string(type) + " 2 " + t + ' ' + t;
    for (int v : nodes) {
        out += ' ';
        out += std::to_string(static_cast<long long>(v) + 1);
    }
    out += '\n';
}

std::string gmsh_text(const HexMesh& mesh, const FeExportOptions& options)
{
    const bool quadratic = is_quadratic(options.element_type);
    const std::size_t nodes = fe_detail::node_count(mesh, options);
    std::string out;
    out.reserve(256 + nodes * 72 + mesh.elements.size() * (quadratic ? 160 : 80));
    out += "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n";

    const auto blocks = fe_detail::block_ids(mesh);
    const long long top_tag = blocks.empty() ? 1 : static_cast<long long>(blocks.back()) + 1;
    // Each region's faces (dimension 2) and nodes (dimension 0) as a physical group of its own tag.
    struct Group {
        int dim;
        long long tag;
        const FeRegion* region;
    };
    std::vector<Group> groups;
    for (std::size_t r = 0; r < options.regions.size(); ++r) {
        const long long tag = top_tag + static_cast<long long>(r) + 1;
        if (!options.regions[r].faces.empty())
            groups.push_back({2, tag, &options.regions[r]});
        if (!options.regions[r].nodes.empty())
            groups.push_back({0, tag, &options.regions[r]});
    }

    out += "$PhysicalNames\n";
    out += std::to_string((blocks.empty() ? 1 : blocks.size()) + groups.size()) + "\n";
    if (blocks.empty())
        out += "3 1 \"" + options.part_name + "\"\n";
    for (int b : blocks)
        out += "3 " + std::to_string(static_cast<long long>(b) + 1) + " \"BLOCK_" + std::to_string(b) + "\"\n";
    for (const Group& g : groups)
        out += std::to_string(g.dim) + ' ' + std::to_string(g.tag) + " \"" + g.region->name + "\"\n";
    out += "$EndPhysicalNames\n";

    out += "$Nodes\n" + std::to_string(nodes) + "\n";
    for (std::size_t i = 0; i < nodes; ++i) {
        out += std::to_string(i + 1);
        const Vec3& p = fe_detail::node_point(mesh, options, i);
        for (int k = 0; k < 3; ++k) {
            out += ' ';
            fe_detail::append_real(out, p[k]);
        }
        out += '\n';
    }
    out += "$EndNodes\n";

    // The region elements, gathered first to count them.
    std::string extra;
    std::size_t id = mesh.elements.size();
    for (const Group& g : groups) {
        if (g.dim == 2) {
            for (const auto& [e, f] : fe_detail::sorted_unique(g.region->faces))
                append_element(extra, ++id, quadratic ? gmsh_quadrangle8 : gmsh_quadrangle, g.tag,
                               fe_detail::face_nodes(mesh, options, e, f));
        } else {
            std::vector<char> in(mesh.points.size(), 0);
            for (int v : g.region->nodes)
                in[static_cast<std::size_t>(v)] = 1;
            for (int v : fe_detail::node_set(mesh, options, in))
                append_element(extra, ++id, gmsh_point, g.tag, {v});
        }
    }

    out += "$Elements\n" + std::to_string(id) + "\n";
    std::vector<int> gmsh_nodes(quadratic ? 20 : 8);
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        const long long tag = mesh.block_of.empty() ? 1LL : static_cast<long long>(mesh.block_of[e]) + 1;
        const std::vector<int> vtk = fe_detail::element_nodes(mesh, options, e);
        if (quadratic) {
            std::copy_n(vtk.begin(), 8, gmsh_nodes.begin());
            for (std::size_t k = 0; k < 12; ++k)
                gmsh_nodes[8 + k] = vtk[8 + static_cast<std::size_t>(gmsh_edge_from_vtk[k])];
            append_element(out, e + 1, gmsh_hexahedron20, tag, gmsh_nodes);
        } else {
            append_element(out, e + 1, gmsh_hexahedron, tag, vtk);
        }
    }
    out += extra;
    out += "$EndElements\n";
    return out;
}

} // namespace

void write_gmsh(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options)
{
    fe_detail::export_text(path, mesh, options, gmsh_text);
}

} // namespace hexmap::io
