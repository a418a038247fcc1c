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
