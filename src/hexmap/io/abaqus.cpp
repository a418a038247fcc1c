#include <array>
#include <string>
#include <string_view>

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

std::string abaqus_text(const HexMesh& mesh, const FeExportOptions& options)
{
    const auto faces = boundary_faces(mesh);
    const auto on_surface = fe_detail::surface_flags(mesh, options, faces);
    std::string out;
    out.reserve(128 + mesh.points.size() * 72 + mesh.elements.size() * 80 + faces.size() * 14);
    out += "*HEADING\n";
    out += options.part_name + ": all-hexahedral mesh by hexmap; units: mm (use N, MPa, t/mm^3)\n";
    out += "** " + std::to_string(mesh.points.size()) + " nodes, " + std::to_string(mesh.elements.size()) +
           " elements, " + std::to_string(faces.size()) + " boundary faces\n";

    out += "*NODE\n";
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        out += std::to_string(i + 1);
        for (int k = 0; k < 3; ++k) {
            out += ", ";
            fe_detail::append_real_within(out, mesh.points[i][k], coordinate_width);
        }
        out += '\n';
    }

    out += options.reduced_integration ? "*ELEMENT, TYPE=C3D8R\n" : "*ELEMENT, TYPE=C3D8\n";
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        out += std::to_string(e + 1);
        for (int v : mesh.elements[e]) {
            out += ", ";
            out += std::to_string(static_cast<long long>(v) + 1);
        }
        out += '\n';
    }

    out += "*ELSET, ELSET=ALL, GENERATE\n1, " + std::to_string(mesh.elements.size()) + ", 1\n";
    DataLines lines(out);
    for (int b : fe_detail::block_ids(mesh)) {
        out += "*ELSET, ELSET=BLOCK_" + std::to_string(b) + "\n";
        for (std::size_t e = 0; e < mesh.block_of.size(); ++e)
            if (mesh.block_of[e] == b)
                lines.add(static_cast<long long>(e) + 1);
        lines.finish();
    }

    bool any_surface_node = false;
    for (char c : on_surface)
        any_surface_node = any_surface_node || c != 0;
    if (any_surface_node) {
        out += "*NSET, NSET=SURFACE\n";
        for (std::size_t i = 0; i < on_surface.size(); ++i)
            if (on_surface[i] != 0)
                lines.add(static_cast<long long>(i) + 1);
        lines.finish();
    }

    if (!faces.empty()) {
        out += "*SURFACE, TYPE=ELEMENT, NAME=OUTER\n";
        for (const auto& [e, f] : faces)
            out += std::to_string(static_cast<long long>(e) + 1) + ", S" +
                   std::to_string(face_labels[static_cast<std::size_t>(f)]) + '\n';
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
    fe_detail::export_text(path, mesh, options, abaqus_text);
}

} // namespace hexmap::io
