// Reader of Gmsh 2.x ASCII meshes (hexahedra only).
#include <algorithm>
#include <array>
#include <string>
#include <unordered_map>
#include <string_view>

#include "hexmap/io/fe_import.h"
#include "hexmap/io/fe_import_detail.h"
#include "hexmap/io/io_detail.h"

namespace hexmap::io {

namespace {

/// Gmsh element types of dimension 0 to 2 up to type 28 (points, lines, triangles and
/// quadrangles up to the orders those numbers cover): the boundary entities a volume mesh file
/// often carries, skipped. Any other type other than the hexahedron is refused, since it may be
/// a volume element.
bool is_lower_dimensional(std::int64_t type)
{
    switch (type) {
    case 1: case 2: case 3: case 8: case 9: case 10: case 15: case 16: case 20: case 21: case 22: case 23:
    case 24: case 25: case 26: case 27: case 28:
        return true;
    default:
        return false;
    }
}

constexpr std::int64_t gmsh_hexahedron = 5;

/// Consumes the token closing a section; fails naming it and what came before.
void expect_end(detail::Cursor& c, const char* end, const std::string& after)
{
    if (c.expect_token(end) != end)
        c.fail(std::string(end) + " expected" + (after.empty() ? "" : " after " + after));
}

} // namespace

HexMesh parse_gmsh(std::string_view text, const std::string& name)
{
    detail::Cursor c(text, name);
    fe_detail::IdMesh m;
    bool format_seen = false, nodes_seen = false;
    std::unordered_map<std::int64_t, int> block_of_physical; // from $PhysicalNames BLOCK_<id>
    std::unordered_map<std::int64_t, std::int64_t> physical_of; // element id -> physical tag
    while (true) {
        const std::string_view section = c.token();
        if (section.empty())
            break;
        if (section == "$MeshFormat") {
            const double version = c.number("format version");
            const std::int64_t file_type = c.integer("file type");
            c.integer("data size");
            if (!(version >= 2 && version < 3))
                c.fail("Gmsh format " + detail::number_text(version) + " is not supported: save the mesh as version 2.2");
            if (file_type != 0)
                c.fail("binary Gmsh files are not supported: save the mesh as ASCII (version 2.2)");
            expect_end(c, "$EndMeshFormat", "");
            format_seen = true;
        } else if (section == "$Nodes") {
            if (!format_seen)
                c.fail("$Nodes before $MeshFormat");
            const std::int64_t n = c.count("node count");
            for (std::int64_t i = 0; i < n; ++i) {
                c.skip_ws();
                m.node_at.push_back(c.pos());
                const std::int64_t id = c.integer("node id");
                Vec3 p;
                for (int k = 0; k < 3; ++k)
                    p[k] = c.number("coordinate");
                m.node_id.push_back(id);
                m.points.push_back(p);
            }
            expect_end(c, "$EndNodes", std::to_string(n) + " nodes");
            nodes_seen = true;
        } else if (section == "$Elements") {
            if (!nodes_seen)
                c.fail("$Elements before $Nodes");
            const std::int64_t n = c.count("element count");
            for (std::int64_t i = 0; i < n; ++i) {
                c.skip_ws();
                const std::size_t at = c.pos();
                const std::int64_t id = c.integer("element id");
                const std::int64_t type = c.integer("element type");
                const std::int64_t tags = c.count("tag count");
                std::int64_t physical = 0;
                for (std::int64_t t = 0; t < tags; ++t) {
                    const std::int64_t v = c.integer("tag");
                    if (t == 0)
                        physical = v;
                }
                if (type == gmsh_hexahedron) {
                    std::array<std::int64_t, 8> nodes{};
                    for (auto& v : nodes)
                        v = c.integer("node id");
                    m.element_id.push_back(id);
                    m.elements.push_back(nodes);
                    m.element_at.push_back(at);
                    if (tags > 0)
                        physical_of[id] = physical;
                } else if (is_lower_dimensional(type)) {
                    c.skip_line();
                } else {
                    c.fail("element " + std::to_string(id) + " has Gmsh type " + std::to_string(type) +
                           ", not an 8-node hexahedron (type 5)");
                }
            }
            expect_end(c, "$EndElements", std::to_string(n) + " elements");
        } else if (section == "$PhysicalNames") {
            const std::int64_t n = c.count("physical name count");
            for (std::int64_t i = 0; i < n; ++i) {
                c.integer("dimension");
                const std::int64_t tag = c.integer("physical tag");
                const std::string_view name_of_tag = fe_detail::unquoted(fe_detail::trim(c.line()));
                if (const int b = fe_detail::block_of_set_name(std::string(name_of_tag)); b >= 0)
                    block_of_physical[tag] = b;
            }
            expect_end(c, "$EndPhysicalNames", std::to_string(n) + " names");
        } else if (section.size() > 1 && section.front() == '$') {
            // Another section ($PhysicalNames, $NodeData, ...): skipped to its end.
            const std::string end = "$End" + std::string(section.substr(1));
            while (true) {
                const std::string_view t = c.token();
                if (t.empty())
                    c.fail(end + " expected before the end of the file");
                if (t == end)
                    break;
            }
        } else {
            c.fail("a section ($MeshFormat, $Nodes, $Elements, ...) expected, found " + detail::shown(section));
        }
    }
    if (!format_seen)
        c.fail_plain("no $MeshFormat: not a Gmsh mesh");
    for (const auto& [id, tag] : physical_of)
        if (const auto it = block_of_physical.find(tag); it != block_of_physical.end())
            m.block_of_id[id] = it->second;
    return fe_detail::resolve(m, text, name);
}

} // namespace hexmap::io
