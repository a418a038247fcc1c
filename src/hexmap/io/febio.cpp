#include <string>
#include <vector>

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

void append_ids(std::string& out, const std::vector<int>& ids)
{
    for (std::size_t i = 0; i < ids.size(); ++i) {
        if (i > 0)
            out += ',';
        out += std::to_string(static_cast<long long>(ids[i]) + 1);
    }
}

/// A `<Surface>` of faces as quad4 (quad8 for the quadratic types), numbered from 1.
void append_surface(std::string& out, const HexMesh& mesh, const FeExportOptions& options, const std::string& name,
                    const std::vector<std::pair<int, int>>& faces)
{
    const char* facet = is_quadratic(options.element_type) ? "quad8" : "quad4";
    out += "\t\t<Surface name=\"" + name + "\">\n";
    for (std::size_t i = 0; i < faces.size(); ++i) {
        out += "\t\t\t<" + std::string(facet) + " id=\"" + std::to_string(i + 1) + "\">";
        append_ids(out, fe_detail::face_nodes(mesh, options, faces[i].first, faces[i].second));
        out += "</" + std::string(facet) + ">\n";
    }
    out += "\t\t</Surface>\n";
}

/// One `<Elements>` part holding `elements` (ascending) under `name`.
void append_part(std::string& out, const HexMesh& mesh, const FeExportOptions& options, const std::string& name,
                 const std::vector<int>& elements)
{
    // FEBio's hex8 numbers its nodes as VTK does, and its hex20 as VTK's quadratic hexahedron.
    out += std::string("\t\t<Elements type=\"") + (is_quadratic(options.element_type) ? "hex20" : "hex8") +
           "\" name=\"" + name + "\">\n";
    for (int e : elements) {
        out += "\t\t\t<elem id=\"" + std::to_string(static_cast<long long>(e) + 1) + "\">";
        append_ids(out, fe_detail::element_nodes(mesh, options, static_cast<std::size_t>(e)));
        out += "</elem>\n";
    }
    out += "\t\t</Elements>\n";
}

std::string febio_text(const HexMesh& mesh, const FeExportOptions& options)
{
    const auto faces = boundary_faces(mesh);
    const auto on_surface = fe_detail::surface_flags(mesh, options, faces);
    const std::size_t nodes = fe_detail::node_count(mesh, options);
    std::string out;
    out.reserve(256 + nodes * 80 + mesh.elements.size() * 90 + faces.size() * 50);
    out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    // part_name is checked to be an identifier, so it cannot end the comment early.
    out += "<!-- " + options.part_name + ": all-hexahedral mesh by hexmap; units: mm (use N, MPa) -->\n";
    out += "<febio_spec version=\"4.0\">\n";
    out += "\t<Module type=\"solid\"/>\n";

    if (!options.materials.empty()) {
        out += "\t<Material>\n";
        for (std::size_t m = 0; m < options.materials.size(); ++m) {
            const FeMaterial& mat = options.materials[m];
            out += "\t\t<material id=\"" + std::to_string(m + 1) + "\" name=\"" + mat.name +
                   "\" type=\"isotropic elastic\">\n";
            if (mat.density > 0) {
                out += "\t\t\t<density>";
                fe_detail::append_real(out, mat.density);
                out += "</density>\n";
            }
            out += "\t\t\t<E>";
            fe_detail::append_real(out, mat.youngs_modulus);
            out += "</E>\n\t\t\t<v>";
            fe_detail::append_real(out, mat.poisson_ratio);
            out += "</v>\n\t\t</material>\n";
        }
        out += "\t</Material>\n";
    }

    out += "\t<Mesh>\n";
    out += "\t\t<Nodes name=\"AllNodes\">\n";
    for (std::size_t i = 0; i < nodes; ++i) {
        out += "\t\t\t<node id=\"" + std::to_string(i + 1) + "\">";
        const Vec3& p = fe_detail::node_point(mesh, options, i);
        for (int k = 0; k < 3; ++k) {
            if (k > 0)
                out += ',';
            fe_detail::append_real(out, p[k]);
        }
        out += "</node>\n";
    }
    out += "\t\t</Nodes>\n";

    // A solid domain is one part: with materials, one part per material, element ids kept.
    if (options.materials.empty()) {
        std::vector<int> all(mesh.elements.size());
        for (std::size_t e = 0; e < all.size(); ++e)
            all[e] = static_cast<int>(e);
        append_part(out, mesh, options, "Part1", all);
    } else {
        for (const FeMaterial& m : options.materials)
            append_part(out, mesh, options, m.name, fe_detail::sorted_unique(m.elements));
    }

    for (int b : fe_detail::block_ids(mesh)) {
        out += "\t\t<ElementSet name=\"BLOCK_" + std::to_string(b) + "\">";
        append_id_list(out, mesh.block_of.size(), [&](std::size_t e) { return mesh.block_of[e] == b; });
        out += "</ElementSet>\n";
    }

    // hex::faces are counter-clockwise seen from outside: the facet normals point outward.
    if (!faces.empty())
        append_surface(out, mesh, options, "outer", faces);

    out += "\t\t<NodeSet name=\"surface\">";
    append_ids(out, fe_detail::node_set(mesh, options, on_surface));
    out += "</NodeSet>\n";

    for (const FeRegion& r : options.regions) {
        if (!r.nodes.empty()) {
            std::vector<char> in(mesh.points.size(), 0);
            for (int v : r.nodes)
                in[static_cast<std::size_t>(v)] = 1;
            out += "\t\t<NodeSet name=\"" + r.name + "\">";
            append_ids(out, fe_detail::node_set(mesh, options, in));
            out += "</NodeSet>\n";
        }
        if (!r.elements.empty()) {
            out += "\t\t<ElementSet name=\"" + r.name + "\">";
            append_ids(out, fe_detail::sorted_unique(r.elements));
            out += "</ElementSet>\n";
        }
        if (!r.faces.empty())
            append_surface(out, mesh, options, r.name, fe_detail::sorted_unique(r.faces));
    }
    out += "\t</Mesh>\n";

    if (!options.materials.empty()) {
        out += "\t<MeshDomains>\n";
        for (const FeMaterial& m : options.materials)
            out += "\t\t<SolidDomain name=\"" + m.name + "\" mat=\"" + m.name + "\"/>\n";
        out += "\t</MeshDomains>\n";
    }
    out += "</febio_spec>\n";
    return out;
}

} // namespace

void write_febio(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options)
{
    fe_detail::export_text(path, mesh, options, febio_text);
}

} // namespace hexmap::io
