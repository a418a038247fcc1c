#include "hexmap/io/fe_import.h"

#include <algorithm>
#include <cctype>
#include <limits>

#include "hexmap/io/fe_import_detail.h"
#include "hexmap/io/io_detail.h"

namespace hexmap::io {

namespace fe_detail {

std::string_view trim(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
        s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
        s.remove_suffix(1);
    return s;
}

std::string_view unquoted(std::string_view s)
{
    return s.size() >= 2 && s.front() == '"' && s.back() == '"' ? s.substr(1, s.size() - 2) : s;
}

int block_of_set_name(const std::string& set_name)
{
    const std::string s = detail::lower(set_name);
    if (s.size() <= 6 || s.compare(0, 6, "block_") != 0)
        return -1;
    std::int64_t v = 0;
    if (!detail::parse_int(std::string_view(s).substr(6), v) || v < 0 || v > std::numeric_limits<int>::max())
        return -1;
    return static_cast<int>(v);
}

std::string line_of(std::string_view text, std::size_t at)
{
    at = std::min(at, text.size());
    return "line " + std::to_string(1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n')) +
           ": ";
}

HexMesh resolve(const IdMesh& m, std::string_view text, const std::string& name)
{
    if (m.elements.empty())
        detail::fail(name, "holds no 8-node hexahedron");
    std::unordered_map<std::int64_t, int> index;
    index.reserve(m.node_id.size());
    HexMesh out;
    out.points = m.points;
    for (std::size_t i = 0; i < m.node_id.size(); ++i) {
        if (!m.points[i].allFinite())
            detail::fail(name, line_of(text, m.node_at[i]) + "node " + std::to_string(m.node_id[i]) +
                                   " has a non-finite coordinate");
        if (!index.emplace(m.node_id[i], static_cast<int>(i)).second)
            detail::fail(name, line_of(text, m.node_at[i]) + "node " + std::to_string(m.node_id[i]) +
                                   " is defined twice");
    }
    std::unordered_map<std::int64_t, int> element_index;
    element_index.reserve(m.element_id.size());
    out.elements.resize(m.elements.size());
    for (std::size_t e = 0; e < m.elements.size(); ++e) {
        if (!element_index.emplace(m.element_id[e], static_cast<int>(e)).second)
            detail::fail(name, line_of(text, m.element_at[e]) + "element " +
                                   std::to_string(m.element_id[e]) + " is defined twice");
        for (std::size_t k = 0; k < 8; ++k) {
            const auto it = index.find(m.elements[e][k]);
            if (it == index.end())
                detail::fail(name, line_of(text, m.element_at[e]) + "element " +
                                       std::to_string(m.element_id[e]) + " refers to node " +
                                       std::to_string(m.elements[e][k]) + ", which is not defined");
            out.elements[e][k] = it->second;
        }
    }
    if (!m.block_of_id.empty() || !m.block_ranges.empty()) {
        std::vector<int> block(m.elements.size(), -1);
        for (const IdMesh::IdRange& r : m.block_ranges)
            for (std::size_t e = 0; e < m.elements.size(); ++e) {
                const std::int64_t id = m.element_id[e];
                // id - first in unsigned arithmetic: it fits whenever id >= first.
                if (id >= r.first && id <= r.last &&
                    (static_cast<std::uint64_t>(id) - static_cast<std::uint64_t>(r.first)) %
                            static_cast<std::uint64_t>(r.step) ==
                        0)
                    block[e] = r.block;
            }
        for (const auto& [id, b] : m.block_of_id)
            if (const auto it = element_index.find(id); it != element_index.end())
                block[static_cast<std::size_t>(it->second)] = b;
        if (std::find(block.begin(), block.end(), -1) == block.end())
            out.block_of = std::move(block);
    }
    return out;
}

} // namespace fe_detail

HexMesh read_abaqus(const std::filesystem::path& path) { return parse_abaqus(detail::read_file(path), path.string()); }

HexMesh read_gmsh(const std::filesystem::path& path) { return parse_gmsh(detail::read_file(path), path.string()); }

HexMesh read_febio(const std::filesystem::path& path) { return parse_febio(detail::read_file(path), path.string()); }

HexMesh read_fe_mesh(const std::filesystem::path& path)
{
    const std::string e = detail::lower(path.extension().string());
    if (e == ".inp")
        return read_abaqus(path);
    if (e == ".msh")
        return read_gmsh(path);
    if (e == ".feb")
        return read_febio(path);
    detail::fail(path.string(), "unknown finite-element mesh extension " + detail::shown(path.extension().string()) +
                                    " (expected .inp, .msh or .feb)");
}

} // namespace hexmap::io
