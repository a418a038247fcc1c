#include <string>

#include "hexmap/io/atomic_file.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/fe_export_detail.h"

namespace hexmap::io {

namespace {

/// Appends ids + 1 as FEBio 4.0 writes a node or element set: one comma-separated list.
template <class Pred>
void append_id_list(std::string& out, std::size_t n, Pred in_set)
{
    bool first = true;
    for (std::size_t i = 0; i < n; ++i) {
        if (!in_set(i))
            continue;
        if (!first)
            out += ',';
        out += std::to_string(i + 1);
        first = false;
    }
}

std::string febio_text(const HexMesh& mesh, const FeExportOptions& options)
{
    const auto faces = boundary_faces(mesh);
    const auto on_surface = fe_detail::surface_flags(mesh, options, faces);
    std::string out;
    out.reserve(256 + mesh.points.size() * 80 + mesh.elements.size() * 90 + faces.size() * 50);
    out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    // part_name is checked to be an identifier, so it cannot end the comment early.
    out += "<!-- " + options.part_name + ": all-hexahedral mesh by hexmap; units: mm (use N, MPa) -->\n";
    out += "<febio_spec version=\"4.0\">\n";
    out += "\t<Module type=\"solid\"/>\n";
    out += "\t<Mesh>\n";

    out += "\t\t<Nodes name=\"AllNodes\">\n";
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        out += "\t\t\t<node id=\"" + std::to_string(i + 1) + "\">";
        for (int k = 0; k < 3; ++k) {
            if (k > 0)
                out += ',';
            fe_detail::append_real(out, mesh.points[i][k]);
        }
        out += "</node>\n";
    }
    out += "\t\t</Nodes>\n";

    // FEBio's hex8 numbers its nodes as VTK does.
    out += "\t\t<Elements type=\"hex8\" name=\"Part1\">\n";
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        out += "\t\t\t<elem id=\"" + std::to_string(e + 1) + "\">";
        for (std::size_t k = 0; k < 8; ++k) {
            if (k > 0)
                out += ',';
            out += std::to_string(static_cast<long long>(mesh.elements[e][k]) + 1);
        }
        out += "</elem>\n";
    }
    out += "\t\t</Elements>\n";

    for (int b : fe_detail::block_ids(mesh)) {
        out += "\t\t<ElementSet name=\"BLOCK_" + std::to_string(b) + "\">";
        append_id_list(out, mesh.block_of.size(), [&](std::size_t e) { return mesh.block_of[e] == b; });
        out += "</ElementSet>\n";
    }

    if (!faces.empty()) {
        // hex::faces are counter-clockwise seen from outside: the quad4 normals point outward.
        out += "\t\t<Surface name=\"outer\">\n";
        for (std::size_t i = 0; i < faces.size(); ++i) {
            const Hex& h = mesh.elements[static_cast<std::size_t>(faces[i].first)];
            out += "\t\t\t<quad4 id=\"" + std::to_string(i + 1) + "\">";
            for (std::size_t k = 0; k < 4; ++k) {
                if (k > 0)
                    out += ',';
                const int local = hex::faces[static_cast<std::size_t>(faces[i].second)][k];
                out += std::to_string(static_cast<long long>(h[static_cast<std::size_t>(local)]) + 1);
            }
            out += "</quad4>\n";
        }
        out += "\t\t</Surface>\n";
    }

    out += "\t\t<NodeSet name=\"surface\">";
    append_id_list(out, on_surface.size(), [&](std::size_t i) { return on_surface[i] != 0; });
    out += "</NodeSet>\n";

    out += "\t</Mesh>\n";
    out += "</febio_spec>\n";
    return out;
}

} // namespace

void write_febio(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options)
{
    fe_detail::export_text(path, mesh, options, febio_text);
}

} // namespace hexmap::io
