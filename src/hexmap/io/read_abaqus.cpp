// Reader of flat Abaqus / CalculiX input decks (hex meshes only).
#include <string>
#include <string_view>
#include <vector>

#include "hexmap/io/fe_import.h"
#include "hexmap/io/fe_import_detail.h"
#include "hexmap/io/io_detail.h"

namespace hexmap::io {

namespace {

using fe_detail::trim;

/// Comma-separated fields of a line, trimmed (an empty last field after a trailing comma is dropped).
std::vector<std::string_view> fields(std::string_view line)
{
    std::vector<std::string_view> out;
    std::size_t b = 0;
    for (std::size_t i = 0; i <= line.size(); ++i)
        if (i == line.size() || line[i] == ',') {
            out.push_back(trim(line.substr(b, i - b)));
            b = i + 1;
        }
    if (!out.empty() && out.back().empty())
        out.pop_back();
    return out;
}

/// A keyword line: its name (upper case, spaces removed) and its parameters (upper-case keys).
struct Keyword {
    std::string name;
    std::vector<std::pair<std::string, std::string>> params;

    [[nodiscard]] std::string param(const std::string& key) const
    {
        for (const auto& [k, v] : params)
            if (k == key)
                return v;
        return {};
    }
    [[nodiscard]] bool has(const std::string& key) const
    {
        for (const auto& [k, v] : params)
            if (k == key)
                return true;
        return false;
    }
};

std::string upper_without_spaces(std::string_view s)
{
    std::string out;
    for (char c : s)
        if (c != ' ' && c != '\t')
            out += static_cast<char>(c >= 'a' && c <= 'z' ? c - 'a' + 'A' : c);
    return out;
}

Keyword keyword_of(std::string_view line)
{
    const auto f = fields(line.substr(1));
    Keyword k;
    k.name = f.empty() ? std::string() : upper_without_spaces(f[0]);
    for (std::size_t i = 1; i < f.size(); ++i) {
        const auto eq = f[i].find('=');
        if (eq == std::string_view::npos)
            k.params.emplace_back(upper_without_spaces(f[i]), std::string());
        else
        {
            k.params.emplace_back(upper_without_spaces(f[i].substr(0, eq)),
                                  std::string(fe_detail::unquoted(trim(f[i].substr(eq + 1)))));
        }
    }
    return k;
}

/// Keywords that generate, copy or move nodes or elements: a reader that skipped them would
/// give a wrong mesh.
bool generates_geometry(const std::string& k)
{
    for (const char* g : {"NGEN", "NFILL", "NCOPY", "NMAP", "ELGEN", "ELCOPY", "SYSTEM"})
        if (k == g)
            return true;
    return false;
}

/// True for the 8-node hexahedra of Abaqus: C3D8 followed by letters only (R, I, H, HS, ...).
bool is_hex8_type(const std::string& type)
{
    if (type.size() < 4 || type.compare(0, 4, "C3D8") != 0)
        return false;
    for (std::size_t i = 4; i < type.size(); ++i)
        if (!(type[i] >= 'A' && type[i] <= 'Z'))
            return false;
    return true;
}

enum class Section { none, node, element, elset, skip };

/// Whether a keyword line goes on on the next line (it ends with a comma).
bool keyword_continues(std::string_view line) { return !line.empty() && line.back() == ','; }

} // namespace

HexMesh parse_abaqus(std::string_view text, const std::string& name)
{
    fe_detail::IdMesh m;
    Section section = Section::none;
    int set_block = -1;        // block id of the current *ELSET, or -1
    int element_block = -1;    // block id of the current *ELEMENT's ELSET, or -1
    bool generate = false;     // the current *ELSET lists start, end, step
    std::vector<std::int64_t> pending; // an element's id and nodes, over continuation lines
    std::size_t pending_at = 0;
    long long line_no = 0;
    bool continued = false; // the data line before ended with a comma
    auto fail_at = [&](long long l, const std::string& what) {
        detail::fail(name, "line " + std::to_string(l) + ": " + what);
    };
    auto integer = [&](std::string_view f, const char* what) {
        std::int64_t v = 0;
        if (!detail::parse_int(f, v))
            fail_at(line_no, std::string(what) + " (an integer) expected, found " + detail::shown(f));
        return v;
    };
    auto finish_element = [&]() {
        if (pending.empty())
            return;
        if (pending.size() != 9)
            detail::fail(name, fe_detail::line_of(text, pending_at) + "element " + std::to_string(pending[0]) +
                                   " has " + std::to_string(pending.size() - 1) + " nodes, 8 expected");
        m.element_id.push_back(pending[0]);
        std::array<std::int64_t, 8> nodes{};
        for (std::size_t k = 0; k < 8; ++k)
            nodes[k] = pending[k + 1];
        m.elements.push_back(nodes);
        m.element_at.push_back(pending_at);
        if (element_block >= 0)
            m.block_of_id[pending[0]] = element_block;
        pending.clear();
    };

    std::size_t pos = 0;
    while (pos < text.size()) {
        const std::size_t end = std::min(text.find('\n', pos), text.size());
        const std::string_view line = trim(text.substr(pos, end - pos));
        const std::size_t line_start = pos;
        pos = end + 1;
        ++line_no;
        if (line.empty() || line.substr(0, 2) == "**")
            continue;
        if (line.front() == '*') {
            if (section == Section::element && !pending.empty())
                finish_element();
            std::string keyword_line(line);
            while (keyword_continues(keyword_line) && pos < text.size()) { // a keyword line ending in a comma goes on
                const std::size_t e2 = std::min(text.find('\n', pos), text.size());
                keyword_line += trim(text.substr(pos, e2 - pos));
                pos = e2 + 1;
                ++line_no;
            }
            const Keyword k = keyword_of(keyword_line);
            section = Section::skip;
            if (k.name == "PART" || k.name == "INSTANCE" || k.name == "ASSEMBLY")
                fail_at(line_no, "*" + k.name + " is not supported: export a flat input file (no parts or assembly)");
            if (k.name == "INCLUDE")
                fail_at(line_no, "*INCLUDE is not supported: the mesh must be in one file");
            if (generates_geometry(k.name))
                fail_at(line_no, "*" + k.name +
                                     " (nodes or elements generated, copied or mapped) is not supported: export the "
                                     "mesh with every node and element listed");
            if (k.name == "NODE") {
                section = Section::node;
            } else if (k.name == "ELEMENT") {
                const std::string type = upper_without_spaces(k.param("TYPE"));
                if (is_hex8_type(type)) {
                    section = Section::element;
                    element_block = fe_detail::block_of_set_name(k.param("ELSET"));
                } else if (type.compare(0, 3, "C3D") == 0 || type.empty()) {
                    fail_at(line_no, "element type " + detail::shown(type.empty() ? "(none)" : type) +
                                         " is not an 8-node hexahedron (C3D8, C3D8R, C3D8I, C3D8H)");
                } // other (shell, membrane, beam, surface) elements are skipped
            } else if (k.name == "ELSET") {
                section = Section::elset;
                set_block = fe_detail::block_of_set_name(k.param("ELSET"));
                generate = k.has("GENERATE");
            }
            continue;
        }
        const auto f = fields(line);
        const bool was_continued = continued;
        continued = line.back() == ','; // a data line ending in a comma goes on on the next line
        switch (section) {
        case Section::none:
            fail_at(line_no, "data before the first keyword: " + detail::shown(line));
            break;
        case Section::node: {
            if (f.size() < 2)
                fail_at(line_no, "a node needs an id and coordinates, found " + detail::shown(line));
            m.node_id.push_back(integer(f[0], "node id"));
            Vec3 p = Vec3::Zero(); // Abaqus: coordinates not given are 0
            for (std::size_t c = 0; c < 3 && c + 1 < f.size(); ++c) {
                double v = 0;
                if (!detail::parse_double(f[c + 1], v))
                    fail_at(line_no, "coordinate expected, found " + detail::shown(f[c + 1]));
                p[static_cast<Eigen::Index>(c)] = v;
            }
            m.points.push_back(p);
            m.node_at.push_back(line_start);
            break;
        }
        case Section::element:
            if (!pending.empty() && !was_continued)
                finish_element(); // fails: the element before is short of nodes
            if (pending.empty())
                pending_at = line_start;
            for (std::string_view x : f) {
                pending.push_back(integer(x, pending.empty() ? "element id" : "node id"));
                if (pending.size() > 9)
                    fail_at(line_no, "element " + std::to_string(pending[0]) + " has more than 8 nodes");
            }
            if (pending.size() == 9)
                finish_element();
            break;
        case Section::elset:
            if (set_block < 0)
                break;
            if (generate) {
                if (f.size() < 2)
                    fail_at(line_no, "*ELSET, GENERATE needs start, end[, step]");
                const std::int64_t a = integer(f[0], "first element"), b = integer(f[1], "last element");
                const std::int64_t step = f.size() > 2 ? integer(f[2], "step") : 1;
                if (step <= 0 || b < a)
                    fail_at(line_no, "*ELSET, GENERATE range " + std::to_string(a) + ", " + std::to_string(b) + ", " +
                                         std::to_string(step) + " is not usable");
                m.block_ranges.push_back({a, b, step, set_block});
            } else {
                for (std::string_view x : f) {
                    std::int64_t v = 0;
                    if (detail::parse_int(x, v)) // names of other sets are not followed
                        m.block_of_id[v] = set_block;
                }
            }
            break;
        case Section::skip:
            break;
        }
    }
    if (!pending.empty())
        finish_element();
    return fe_detail::resolve(m, text, name);
}

} // namespace hexmap::io
