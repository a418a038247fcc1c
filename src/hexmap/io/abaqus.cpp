#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/fe_export_detail.h"

namespace hexmap::io {

namespace {

/// Abaqus C3D8 faces S1..S6 as 1-based element node numbers (Abaqus Analysis User's Guide,
/// three-dimensional solid element library, "face 1: 1-2-3-4 face" and so on).
constexpr std::array<std::array<int, 4>, 6> abaqus_faces{{
    {1, 2, 3, 4}, {5, 8, 7, 6}, {1, 5, 6, 2}, {2, 6, 7, 3}, {3, 7, 8, 4}, {4, 8, 5, 1},
}};

/// Label (1..6) of the Abaqus face with the same node set as hexmap's local face `f`. The
/// C3D8 node order equals VTK's, so node k (0-based) of hexmap is node k + 1 of Abaqus.
constexpr int label_of(std::size_t f)
{
    for (std::size_t s = 0; s < 6; ++s) {
        int matched = 0;
        for (int a : hex::faces[f])
            for (int b : abaqus_faces[s])
                matched += a + 1 == b ? 1 : 0;
        if (matched == 4)
            return static_cast<int>(s) + 1;
    }
    return 0;
}

constexpr std::array<int, 6> face_labels{label_of(0), label_of(1), label_of(2),
                                         label_of(3), label_of(4), label_of(5)};
static_assert(face_labels[0] != 0 && face_labels[1] != 0 && face_labels[2] != 0 && face_labels[3] != 0 &&
                  face_labels[4] != 0 && face_labels[5] != 0,
              "every hex face has an Abaqus label");

/// Abaqus (and CalculiX) data lines: at most 16 entries and 132 characters, no trailing comma.
class DataLines {
public:
    explicit DataLines(std::string& out) : out_(out) {}

    void add(std::string_view entry)
    {
        if (count_ > 0 && (count_ == 16 || length_ + 2 + entry.size() > 132)) {
            out_ += '\n';
            count_ = 0;
            length_ = 0;
        }
        if (count_ > 0) {
            out_ += ", ";
            length_ += 2;
        }
        out_ += entry;
        length_ += entry.size();
        ++count_;
    }
    void add(long long id) { add(std::to_string(id)); }
    void finish()
    {
        if (count_ > 0)
            out_ += '\n';
        count_ = 0;
        length_ = 0;
    }

private:
    std::string& out_;
    int count_ = 0;
    std::size_t length_ = 0;
};

/// CalculiX reads a coordinate from the first 20 characters of its field only.
constexpr int coordinate_width = 20;

/// An element line: id and nodes, going on over further lines (each but the last ending in a
/// comma) so that no line has more than 16 entries or 132 characters.
void append_element(std::string& out, std::size_t e, const std::vector<int>& nodes)
{
    std::string line = std::to_string(e + 1);
    int count = 1;
    for (int v : nodes) {
        const std::string id = std::to_string(static_cast<long long>(v) + 1);
        // Room for ", id" and the comma that would end the line if it went on.
        if (count == 16 || line.size() + 2 + id.size() + 1 > 132) {
            out += line + ",\n";
            line = id;
            count = 1;
            continue;
        }
        line += ", " + id;
        ++count;
    }
    out += line + '\n';
}

void append_ids(DataLines& lines, const std::vector<int>& ids)
{
    for (int i : ids)
        lines.add(static_cast<long long>(i) + 1);
    lines.finish();
}

void append_faces(std::string& out, const std::vector<std::pair<int, int>>& faces)
{
    for (const auto& [e, f] : faces)
        out += std::to_string(static_cast<long long>(e) + 1) + ", S" +
               std::to_string(face_labels[static_cast<std::size_t>(f)]) + '\n';
}

std::string deck(const HexMesh& mesh, const FeExportOptions& options)
{
    const auto faces = boundary_faces(mesh);
    const auto on_surface = fe_detail::surface_flags(mesh, options, faces);
    const std::size_t nodes = fe_detail::node_count(mesh, options);
    const bool quadratic = is_quadratic(options.element_type);
    std::string out;
    out.reserve(128 + nodes * 72 + mesh.elements.size() * (quadratic ? 160 : 80) + faces.size() * 14);
    out += "*HEADING\n";
    out += options.part_name + ": all-hexahedral mesh by hexmap; units: mm (use N, MPa, t/mm^3)\n";
    out += "** " + std::to_string(nodes) + " nodes, " + std::to_string(mesh.elements.size()) + " elements, " +
           std::to_string(faces.size()) + " boundary faces\n";

    out += "*NODE\n";
    for (std::size_t i = 0; i < nodes; ++i) {
        out += std::to_string(i + 1);
        const Vec3& p = fe_detail::node_point(mesh, options, i);
        for (int k = 0; k < 3; ++k) {
            out += ", ";
            fe_detail::append_real_within(out, p[k], coordinate_width);
        }
        out += '\n';
    }

    out += std::string("*ELEMENT, TYPE=") + abaqus_element_name(fe_detail::written_type(options)) + "\n";
    for (std::size_t e = 0; e < mesh.elements.size(); ++e)
        append_element(out, e, fe_detail::element_nodes(mesh, options, e)); // C3D20 order is VTK's

    out += "*ELSET, ELSET=ALL, GENERATE\n1, " + std::to_string(mesh.elements.size()) + ", 1\n";
    DataLines lines(out);
    for (int b : fe_detail::block_ids(mesh)) {
        out += "*ELSET, ELSET=BLOCK_" + std::to_string(b) + "\n";
        for (std::size_t e = 0; e < mesh.block_of.size(); ++e)
            if (mesh.block_of[e] == b)
                lines.add(static_cast<long long>(e) + 1);
        lines.finish();
    }

    const std::vector<int> surface = fe_detail::node_set(mesh, options, on_surface);
    if (!surface.empty()) {
        out += "*NSET, NSET=SURFACE\n";
        append_ids(lines, surface);
    }

    if (!faces.empty()) {
        out += "*SURFACE, TYPE=ELEMENT, NAME=OUTER\n";
        append_faces(out, faces);
    }

    for (const FeRegion& r : options.regions) {
        if (!r.nodes.empty()) {
            std::vector<char> in(mesh.points.size(), 0);
            for (int v : r.nodes)
                in[static_cast<std::size_t>(v)] = 1;
            out += "*NSET, NSET=" + r.name + "\n";
            append_ids(lines, fe_detail::node_set(mesh, options, in));
        }
        if (!r.elements.empty()) {
            out += "*ELSET, ELSET=" + r.name + "\n";
            append_ids(lines, fe_detail::sorted_unique(r.elements));
        }
        if (!r.faces.empty()) {
            out += "*SURFACE, TYPE=ELEMENT, NAME=" + r.name + "\n";
            append_faces(out, fe_detail::sorted_unique(r.faces));
        }
    }

    for (const FeMaterial& m : options.materials) {
        out += "*ELSET, ELSET=" + m.name + "\n";
        append_ids(lines, fe_detail::sorted_unique(m.elements));
        out += "*MATERIAL, NAME=" + m.name + "\n*ELASTIC\n";
        fe_detail::append_real_within(out, m.youngs_modulus, coordinate_width);
        out += ", ";
        fe_detail::append_real_within(out, m.poisson_ratio, coordinate_width);
        out += '\n';
        if (m.density > 0) {
            out += "*DENSITY\n";
            fe_detail::append_real_within(out, m.density, coordinate_width);
            out += '\n';
        }
        out += "*SOLID SECTION, ELSET=" + m.name + ", MATERIAL=" + m.name + "\n";
    }
    return out;
}

} // namespace

int abaqus_face_label(int face)
{
    if (face < 0 || face > 5)
        throw InvalidInput("abaqus_face_label: local face " + std::to_string(face) + " is not in 0..5");
    return face_labels[static_cast<std::size_t>(face)];
}

void write_abaqus(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options)
{
    fe_detail::export_text(path, mesh, options, deck);
}

std::string abaqus_text(const HexMesh& mesh, const FeExportOptions& options, const std::string& name)
{
    fe_detail::check_exportable(mesh, options, name);
    return deck(mesh, options);
}

} // namespace hexmap::io
