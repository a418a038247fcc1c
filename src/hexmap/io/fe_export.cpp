#include "hexmap/io/fe_export.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <system_error>

#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/fe_export_detail.h"

namespace hexmap::io {

namespace fe_detail {

namespace {

[[noreturn]] void cannot_write(const std::string& name, const std::string& what)
{
    throw IoError(name + ": cannot write: " + what);
}

bool valid_name(const std::string& s)
{
    auto letter = [](char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); };
    auto digit = [](char c) { return c >= '0' && c <= '9'; };
    if (s.empty() || s.size() > 64 || !letter(s[0]))
        return false;
    return std::all_of(s.begin(), s.end(), [&](char c) { return letter(c) || digit(c) || c == '_'; });
}

std::string upper(std::string s)
{
    for (char& c : s)
        if (c >= 'a' && c <= 'z')
            c = static_cast<char>(c - 'a' + 'A');
    return s;
}

/// Names the writers give sets of their own: ALL, SURFACE, OUTER, BLOCK_<digits>.
bool reserved_name(const std::string& name)
{
    const std::string u = upper(name);
    if (u == "ALL" || u == "SURFACE" || u == "OUTER")
        return true;
    return u.size() > 6 && u.compare(0, 6, "BLOCK_") == 0 &&
           std::all_of(u.begin() + 6, u.end(), [](char c) { return c >= '0' && c <= '9'; });
}

/// The VTK quadratic-hexahedron edges as indices into hex::edges (which lists 3-2 before 0-3
/// and 3-7 before 2-6).
constexpr std::array<int, 12> vtk_quadratic_edges{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 10};

/// Index into hex::edges of the edge joining local corners a and b.
int edge_between(int a, int b)
{
    for (std::size_t k = 0; k < 12; ++k)
        if ((hex::edges[k][0] == a && hex::edges[k][1] == b) || (hex::edges[k][0] == b && hex::edges[k][1] == a))
            return static_cast<int>(k);
    return -1;
}

void check_quadratic(const HexMesh& mesh, const FeExportOptions& o, const std::string& name)
{
    const MidEdgeNodes& m = o.mid_edge;
    const std::string type = abaqus_element_name(written_type(o));
    if (m.of_element.size() != mesh.elements.size())
        cannot_write(name, std::string("mid_edge has nodes for ") + std::to_string(m.of_element.size()) +
                               " elements, the mesh has " + std::to_string(mesh.elements.size()) + " (" + type +
                               " needs the mid-edge nodes of every element: make them with make_mid_edge_nodes)");
    constexpr auto max_count = static_cast<std::size_t>(std::numeric_limits<int>::max() - 1);
    if (m.points.size() > max_count - mesh.points.size())
        cannot_write(name, "too many nodes");
    for (std::size_t k = 0; k < m.points.size(); ++k)
        if (!m.points[k].allFinite())
            cannot_write(name, "mid-edge node " + std::to_string(k) + " has a non-finite coordinate");
    const auto np = static_cast<long long>(m.points.size());
    for (std::size_t e = 0; e < m.of_element.size(); ++e)
        for (int k : m.of_element[e])
            if (k < 0 || k >= np)
                cannot_write(name, "mid_edge: element " + std::to_string(e) + " refers to mid-edge node " +
                                       std::to_string(k) + ", there are " + std::to_string(np));
}

/// Checks a region or material name; `seen` holds the upper-case names so far.
void check_set_name(const std::string& set_name, const char* what, std::vector<std::string>& seen,
                    const std::string& name)
{
    if (!valid_name(set_name))
        cannot_write(name, std::string(what) + " name '" + set_name +
                               "' is not a letter followed by letters, digits or '_' (64 at most)");
    if (reserved_name(set_name))
        cannot_write(name, std::string(what) + " name '" + set_name +
                               "' is one the writer uses itself (ALL, SURFACE, OUTER, BLOCK_<n>)");
    const std::string u = upper(set_name);
    if (std::find(seen.begin(), seen.end(), u) != seen.end())
        cannot_write(name, std::string(what) + " name '" + set_name +
                               "' is used twice (region and material names must differ, ignoring case)");
    seen.push_back(u);
}

void check_regions_and_materials(const HexMesh& mesh, const FeExportOptions& o, const std::string& name)
{
    std::vector<std::string> seen;
    const auto np = static_cast<long long>(mesh.points.size());
    const auto ne = static_cast<long long>(mesh.elements.size());
    for (const FeRegion& r : o.regions) {
        check_set_name(r.name, "region", seen, name);
        if (r.nodes.empty() && r.elements.empty() && r.faces.empty())
            cannot_write(name, "region '" + r.name + "' is empty");
        for (int v : r.nodes)
            if (v < 0 || v >= np)
                cannot_write(name, "region '" + r.name + "' has node " + std::to_string(v) + ", the mesh has " +
                                       std::to_string(np) + " nodes");
        for (int e : r.elements)
            if (e < 0 || e >= ne)
                cannot_write(name, "region '" + r.name + "' has element " + std::to_string(e) + ", the mesh has " +
                                       std::to_string(ne) + " elements");
        for (const auto& [e, f] : r.faces)
            if (e < 0 || e >= ne || f < 0 || f > 5)
                cannot_write(name, "region '" + r.name + "' has face (" + std::to_string(e) + ", " +
                                       std::to_string(f) + "): the element must be in 0.." + std::to_string(ne - 1) +
                                       ", the local face in 0..5");
    }
    if (o.materials.empty())
        return;
    std::vector<int> owner(mesh.elements.size(), -1);
    for (std::size_t m = 0; m < o.materials.size(); ++m) {
        const FeMaterial& mat = o.materials[m];
        check_set_name(mat.name, "material", seen, name);
        if (!(std::isfinite(mat.youngs_modulus) && mat.youngs_modulus > 0))
            cannot_write(name, "material '" + mat.name + "' has Young's modulus " + std::to_string(mat.youngs_modulus) +
                                   " MPa (must be > 0)");
        if (!(mat.poisson_ratio > -1 && mat.poisson_ratio < 0.5))
            cannot_write(name, "material '" + mat.name + "' has Poisson's ratio " + std::to_string(mat.poisson_ratio) +
                                   " (must be in (-1, 0.5))");
        if (!(std::isfinite(mat.density) && mat.density >= 0))
            cannot_write(name, "material '" + mat.name + "' has density " + std::to_string(mat.density) +
                                   " t/mm^3 (must be >= 0)");
        for (int e : mat.elements) {
            if (e < 0 || e >= ne)
                cannot_write(name, "material '" + mat.name + "' has element " + std::to_string(e) +
                                       ", the mesh has " + std::to_string(ne) + " elements");
            int& w = owner[static_cast<std::size_t>(e)];
            if (w >= 0)
                cannot_write(name, "element " + std::to_string(e) + " is in two materials ('" +
                                       o.materials[static_cast<std::size_t>(w)].name + "' and '" + mat.name +
                                       "'), or listed twice");
            w = static_cast<int>(m);
        }
    }
    const auto none = std::find(owner.begin(), owner.end(), -1);
    if (none != owner.end())
        cannot_write(name, "element " + std::to_string(none - owner.begin()) + " is in no material (" +
                               std::to_string(std::count(owner.begin(), owner.end(), -1)) +
                               " elements are; every element needs one when materials are given)");
}

} // namespace

void check_exportable(const HexMesh& mesh, const FeExportOptions& options, const std::string& name)
{
    // Ids are 1-based ints in every format.
    constexpr auto max_count = static_cast<std::size_t>(std::numeric_limits<int>::max() - 1);
    if (mesh.elements.empty())
        cannot_write(name, "the mesh has no element");
    if (mesh.points.size() > max_count || mesh.elements.size() > max_count)
        cannot_write(name, "too many nodes or elements");
    for (std::size_t i = 0; i < mesh.points.size(); ++i)
        if (!mesh.points[i].allFinite())
            cannot_write(name, "node " + std::to_string(i) + " has a non-finite coordinate");
    const auto np = static_cast<long long>(mesh.points.size());
    for (std::size_t e = 0; e < mesh.elements.size(); ++e)
        for (int v : mesh.elements[e])
            if (v < 0 || v >= np)
                cannot_write(name, "element " + std::to_string(e) + " refers to node " + std::to_string(v) +
                                       ", the mesh has " + std::to_string(np) + " nodes");
    if (!mesh.block_of.empty()) {
        if (mesh.block_of.size() != mesh.elements.size())
            cannot_write(name, "block_of has " + std::to_string(mesh.block_of.size()) + " entries for " +
                                   std::to_string(mesh.elements.size()) + " elements");
        for (std::size_t e = 0; e < mesh.block_of.size(); ++e)
            if (mesh.block_of[e] < 0 || mesh.block_of[e] == std::numeric_limits<int>::max())
                cannot_write(name, "element " + std::to_string(e) + " has block id " +
                                       std::to_string(mesh.block_of[e]));
    }
    if (!options.surface_nodes.empty() && options.surface_nodes.size() != mesh.points.size())
        cannot_write(name, "surface_nodes has " + std::to_string(options.surface_nodes.size()) +
                               " flags for " + std::to_string(mesh.points.size()) + " nodes");
    if (!valid_name(options.part_name))
        cannot_write(name, "part name '" + options.part_name +
                               "' is not a letter followed by letters, digits or '_' (64 at most)");
    if (options.reduced_integration && options.element_type == FeElementType::c3d8i)
        cannot_write(name, "reduced integration asked for C3D8I elements (choose one)");
    if (is_quadratic(options.element_type))
        check_quadratic(mesh, options, name);
    check_regions_and_materials(mesh, options, name);
}

FeElementType written_type(const FeExportOptions& options)
{
    if (!options.reduced_integration)
        return options.element_type;
    if (options.element_type == FeElementType::c3d8)
        return FeElementType::c3d8r;
    if (options.element_type == FeElementType::c3d20)
        return FeElementType::c3d20r;
    return options.element_type;
}

std::size_t node_count(const HexMesh& mesh, const FeExportOptions& options)
{
    return mesh.points.size() + (is_quadratic(options.element_type) ? options.mid_edge.points.size() : 0);
}

const Vec3& node_point(const HexMesh& mesh, const FeExportOptions& options, std::size_t i)
{
    return i < mesh.points.size() ? mesh.points[i] : options.mid_edge.points[i - mesh.points.size()];
}

std::vector<int> element_nodes(const HexMesh& mesh, const FeExportOptions& options, std::size_t e)
{
    const Hex& h = mesh.elements[e];
    std::vector<int> out(h.begin(), h.end());
    if (is_quadratic(options.element_type)) {
        const int n = static_cast<int>(mesh.points.size());
        for (int k : vtk_quadratic_edges)
            out.push_back(n + options.mid_edge.of_element[e][static_cast<std::size_t>(k)]);
    }
    return out;
}

std::vector<int> face_nodes(const HexMesh& mesh, const FeExportOptions& options, int e, int f)
{
    const auto ue = static_cast<std::size_t>(e);
    const auto& local = hex::faces[static_cast<std::size_t>(f)];
    std::vector<int> out;
    for (int c : local)
        out.push_back(mesh.elements[ue][static_cast<std::size_t>(c)]);
    if (is_quadratic(options.element_type)) {
        const int n = static_cast<int>(mesh.points.size());
        for (std::size_t k = 0; k < 4; ++k) {
            const int edge = edge_between(local[k], local[(k + 1) % 4]);
            out.push_back(n + options.mid_edge.of_element[ue][static_cast<std::size_t>(edge)]);
        }
    }
    return out;
}

std::vector<int> node_set(const HexMesh& mesh, const FeExportOptions& options, const std::vector<char>& corner)
{
    std::vector<int> out;
    for (std::size_t i = 0; i < corner.size(); ++i)
        if (corner[i] != 0)
            out.push_back(static_cast<int>(i));
    if (!is_quadratic(options.element_type))
        return out;
    std::vector<char> mid(options.mid_edge.points.size(), 0);
    for (std::size_t e = 0; e < mesh.elements.size(); ++e)
        for (std::size_t k = 0; k < 12; ++k) {
            const Hex& h = mesh.elements[e];
            if (corner[static_cast<std::size_t>(h[static_cast<std::size_t>(hex::edges[k][0])])] != 0 &&
                corner[static_cast<std::size_t>(h[static_cast<std::size_t>(hex::edges[k][1])])] != 0)
                mid[static_cast<std::size_t>(options.mid_edge.of_element[e][k])] = 1;
        }
    const int n = static_cast<int>(mesh.points.size());
    for (std::size_t k = 0; k < mid.size(); ++k)
        if (mid[k] != 0)
            out.push_back(n + static_cast<int>(k));
    return out;
}

std::vector<int> sorted_unique(std::vector<int> ids)
{
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    return ids;
}

std::vector<std::pair<int, int>> sorted_unique(std::vector<std::pair<int, int>> faces)
{
    std::sort(faces.begin(), faces.end());
    faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
    return faces;
}

std::vector<char> surface_flags(const HexMesh& mesh, const FeExportOptions& options,
                                const std::vector<std::pair<int, int>>& faces)
{
    if (!options.surface_nodes.empty())
        return options.surface_nodes;
    std::vector<char> on(mesh.points.size(), 0);
    for (const auto& [e, f] : faces)
        for (int k : hex::faces[static_cast<std::size_t>(f)])
            on[static_cast<std::size_t>(mesh.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(k)])] = 1;
    return on;
}

std::vector<int> block_ids(const HexMesh& mesh)
{
    std::vector<int> ids = mesh.block_of;
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    return ids;
}

void append_real(std::string& out, double v)
{
    char buf[40];
    const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, ec == std::errc() ? p : buf);
}

void append_real_within(std::string& out, double v, int width)
{
    char buf[40];
    std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
    for (int digits = 16; digits >= 0 && (r.ec != std::errc() || r.ptr - buf > width); --digits)
        r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific, digits);
    out.append(buf, r.ec == std::errc() ? r.ptr : buf);
}

void write_text(const std::filesystem::path& path, std::string_view text, const std::string& name)
{
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    if (!o)
        throw IoError(name + ": cannot open for writing");
    o.write(text.data(), static_cast<std::streamsize>(text.size()));
    o.close();
    if (!o)
        throw IoError(name + ": write error");
}

void export_text(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options,
                 std::string (*text)(const HexMesh&, const FeExportOptions&))
{
    const std::string name = path.string();
    check_exportable(mesh, options, name);
    const std::string t = text(mesh, options);
    write_atomically(path, [&](const std::filesystem::path& tmp) { write_text(tmp, t, name); });
}

} // namespace fe_detail

std::vector<std::pair<int, int>> boundary_faces(const HexMesh& mesh)
{
    const auto np = static_cast<long long>(mesh.points.size());
    struct Face {
        std::array<int, 4> key; // sorted node ids
        long long id;           // 6 * element + local face
    };
    std::vector<Face> all;
    all.reserve(6 * mesh.elements.size());
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        const Hex& h = mesh.elements[e];
        for (int v : h)
            if (v < 0 || v >= np)
                throw InvalidInput("boundary_faces: element " + std::to_string(e) + " refers to node " +
                                   std::to_string(v) + ", the mesh has " + std::to_string(np) + " nodes");
        for (std::size_t f = 0; f < 6; ++f) {
            Face face{};
            for (std::size_t k = 0; k < 4; ++k)
                face.key[k] = h[static_cast<std::size_t>(hex::faces[f][k])];
            std::sort(face.key.begin(), face.key.end());
            face.id = static_cast<long long>(6 * e + f);
            all.push_back(face);
        }
    }
    std::sort(all.begin(), all.end(), [](const Face& a, const Face& b) {
        return a.key != b.key ? a.key < b.key : a.id < b.id;
    });
    std::vector<long long> ids;
    for (std::size_t i = 0; i < all.size();) {
        std::size_t j = i + 1;
        while (j < all.size() && all[j].key == all[i].key)
            ++j;
        if (j - i == 1)
            ids.push_back(all[i].id);
        i = j;
    }
    std::sort(ids.begin(), ids.end());
    std::vector<std::pair<int, int>> out;
    out.reserve(ids.size());
    for (long long id : ids)
        out.emplace_back(static_cast<int>(id / 6), static_cast<int>(id % 6));
    return out;
}

const char* abaqus_element_name(FeElementType t)
{
    switch (t) {
    case FeElementType::c3d8: return "C3D8";
    case FeElementType::c3d8r: return "C3D8R";
    case FeElementType::c3d8i: return "C3D8I";
    case FeElementType::c3d20: return "C3D20";
    case FeElementType::c3d20r: return "C3D20R";
    }
    return "C3D8";
}

FeElementType parse_fe_element_type(const std::string& name)
{
    const std::string u = fe_detail::upper(name);
    for (FeElementType t : {FeElementType::c3d8, FeElementType::c3d8r, FeElementType::c3d8i, FeElementType::c3d20,
                            FeElementType::c3d20r})
        if (u == abaqus_element_name(t))
            return t;
    throw InvalidInput("unknown element type '" + name + "' (use c3d8, c3d8r, c3d8i, c3d20 or c3d20r)");
}

void write_fe_mesh(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options)
{
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; });
    if (ext == ".inp")
        write_abaqus(path, mesh, options);
    else if (ext == ".feb")
        write_febio(path, mesh, options);
    else if (ext == ".msh")
        write_gmsh(path, mesh, options);
    else
        throw IoError(path.string() + ": cannot write: unknown finite-element format '" + ext +
                      "' (use .inp, .feb or .msh)");
}

} // namespace hexmap::io
