#include "hexmap/io/io.h"

#include <cctype>
#include <cstring>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <system_error>

#include "hexmap/io/atomic_file.h"
#include "hexmap/io/io_detail.h"

namespace hexmap::io {
namespace detail {

void fail(const std::string& name, const std::string& what) { throw IoError(name + ": " + what); }

std::string read_file(const std::filesystem::path& path)
{
    const std::string name = path.string();
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
        fail(name, "cannot open: no such file");
    if (std::filesystem::is_directory(path, ec))
        fail(name, "cannot open: is a directory");
    std::ifstream in(path, std::ios::binary);
    if (!in)
        fail(name, "cannot open for reading");
    std::string data;
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    if (size > 0) {
        in.seekg(0, std::ios::beg);
        data.resize(static_cast<std::size_t>(size));
        in.read(data.data(), size);
        if (in.gcount() != size)
            fail(name, "read error");
    } else {
        // Not seekable (a pipe) or empty: read as a stream.
        in.clear();
        in.seekg(0, std::ios::beg);
        data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    return data;
}

std::string lower(std::string_view s)
{
    std::string r(s);
    for (char& c : r)
        if (c >= 'A' && c <= 'Z')
            c = static_cast<char>(c - 'A' + 'a');
    return r;
}

std::string shown(std::string_view s)
{
    constexpr std::size_t max_len = 40;
    std::string r = "'";
    for (std::size_t i = 0; i < s.size() && i < max_len; ++i) {
        const auto c = static_cast<unsigned char>(s[i]);
        if (c >= 0x20 && c < 0x7f) {
            r += static_cast<char>(c);
        } else {
            static const char* hex = "0123456789abcdef";
            r += "\\x";
            r += hex[c >> 4];
            r += hex[c & 15];
        }
    }
    if (s.size() > max_len)
        r += "...";
    return r + "'";
}

std::string number_text(double v)
{
    char buf[32];
    const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return ec == std::errc() ? std::string(buf, p) : std::string("?");
}

std::int64_t checked_mul(std::int64_t a, std::int64_t b, const std::string& name, const char* what)
{
    std::int64_t r = 0;
    if (a < 0 || b < 0 || __builtin_mul_overflow(a, b, &r))
        fail(name, std::string(what) + " is too large");
    return r;
}

const char* vtk_cell_type_name(long long type)
{
    switch (type) {
    case 0: return "empty cell";
    case 1: return "vertex";
    case 2: return "poly-vertex";
    case 3: return "line";
    case 4: return "poly-line";
    case 5: return "triangle";
    case 6: return "triangle strip";
    case 7: return "polygon";
    case 8: return "pixel";
    case 9: return "quad";
    case 10: return "tetra";
    case 11: return "voxel";
    case 12: return "hexahedron";
    case 13: return "wedge";
    case 14: return "pyramid";
    case 15: return "pentagonal prism";
    case 16: return "hexagonal prism";
    case 21: return "quadratic edge";
    case 22: return "quadratic triangle";
    case 23: return "quadratic quad";
    case 24: return "quadratic tetra";
    case 25: return "quadratic hexahedron";
    case 26: return "quadratic wedge";
    case 27: return "quadratic pyramid";
    case 29: return "triquadratic hexahedron";
    case 42: return "polyhedron";
    default: return "unknown";
    }
}

namespace {

// Whole-token number parsing, a leading '+' allowed.
template <class T> bool parse_number(std::string_view tok, T& out)
{
    if (!tok.empty() && tok.front() == '+')
        tok.remove_prefix(1);
    if (tok.empty())
        return false;
    const char* end = tok.data() + tok.size();
    const auto [p, ec] = std::from_chars(tok.data(), end, out);
    return ec == std::errc() && p == end;
}

} // namespace

bool parse_double(std::string_view tok, double& out) { return parse_number(tok, out); }

bool parse_int(std::string_view tok, std::int64_t& out) { return parse_number(tok, out); }

namespace {
bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }
} // namespace

void Cursor::skip_ws()
{
    while (pos_ < s_.size() && is_ws(s_[pos_]))
        ++pos_;
}

std::string_view Cursor::token()
{
    skip_ws();
    const std::size_t b = pos_;
    while (pos_ < s_.size() && !is_ws(s_[pos_]))
        ++pos_;
    return s_.substr(b, pos_ - b);
}

std::string_view Cursor::peek_token()
{
    const std::size_t saved = pos_;
    const std::string_view t = token();
    pos_ = saved;
    return t;
}

std::string_view Cursor::expect_token(const char* what)
{
    const std::string_view t = token();
    if (t.empty())
        fail(std::string("unexpected end of file, ") + what + " expected");
    return t;
}

bool Cursor::line_has_token() const
{
    for (std::size_t p = pos_; p < s_.size() && s_[p] != '\n'; ++p)
        if (!is_ws(s_[p]))
            return true;
    return false;
}

void Cursor::skip_line()
{
    while (pos_ < s_.size() && s_[pos_] != '\n')
        ++pos_;
    if (pos_ < s_.size())
        ++pos_;
}

std::string_view Cursor::line()
{
    const std::size_t b = pos_;
    while (pos_ < s_.size() && s_[pos_] != '\n')
        ++pos_;
    std::string_view l = s_.substr(b, pos_ - b);
    if (pos_ < s_.size())
        ++pos_;
    if (!l.empty() && l.back() == '\r')
        l.remove_suffix(1);
    return l;
}

double Cursor::number(const char* what)
{
    const std::string_view t = expect_token(what);
    double v = 0;
    if (!parse_double(t, v))
        fail(std::string(what) + " expected, found " + shown(t));
    return v;
}

std::int64_t Cursor::integer(const char* what)
{
    const std::string_view t = expect_token(what);
    std::int64_t v = 0;
    if (!parse_int(t, v))
        fail(std::string(what) + " (an integer) expected, found " + shown(t));
    return v;
}

std::int64_t Cursor::count(const char* what)
{
    const std::int64_t v = integer(what);
    if (v < 0)
        fail(std::string(what) + " is negative (" + std::to_string(v) + ")");
    // No count of items can exceed the bytes of the file (bit arrays pack 8 per byte).
    if (static_cast<std::uint64_t>(v) > 8 * static_cast<std::uint64_t>(s_.size()) + 64)
        fail(std::string(what) + " " + std::to_string(v) + " cannot fit in a file of " +
             std::to_string(s_.size()) + " bytes");
    return v;
}

std::string_view Cursor::bytes(std::size_t n, const char* what)
{
    if (n > remaining())
        fail_plain(std::string("truncated: ") + what + " needs " + std::to_string(n) + " bytes, " +
                   std::to_string(remaining()) + " left");
    const std::string_view r = s_.substr(pos_, n);
    pos_ += n;
    return r;
}

void Cursor::fail(const std::string& what) const
{
    const std::size_t end = std::min(pos_, s_.size());
    const auto line_no = 1 + std::count(s_.begin(), s_.begin() + static_cast<std::ptrdiff_t>(end), '\n');
    detail::fail(name_, "line " + std::to_string(line_no) + ": " + what);
}

void check_surface(const TriangleSurface& s, const std::string& name)
{
    if (s.triangles.empty())
        fail(name, "holds no triangle");
    const auto n = static_cast<long long>(s.points.size());
    for (std::size_t f = 0; f < s.triangles.size(); ++f)
        for (int v : s.triangles[f])
            if (v < 0 || v >= n)
                fail(name, "triangle " + std::to_string(f) + " refers to point " + std::to_string(v) +
                               ", the file has " + std::to_string(n) + " points");
    for (std::size_t i = 0; i < s.points.size(); ++i)
        if (!s.points[i].allFinite())
            fail(name, "point " + std::to_string(i) + " has a non-finite coordinate");
}

bool write_as_int(const CellArray& a)
{
    const bool by_name = a.name == "Mesh_Seed" ||
                         (a.name.size() >= 3 && a.name.compare(a.name.size() - 3, 3, "_id") == 0);
    if (!by_name)
        return false;
    return std::all_of(a.values.begin(), a.values.end(), [](double v) {
        return std::isfinite(v) && v == std::floor(v) && v >= std::numeric_limits<int>::min() &&
               v <= std::numeric_limits<int>::max();
    });
}

void validate_grid_for_writing(const HexGrid& grid, const std::string& name)
{
    const auto np = static_cast<long long>(grid.points.size());
    if (np > std::numeric_limits<int>::max() || grid.cells.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
        fail(name, "cannot write: too many points or cells");
    for (std::size_t i = 0; i < grid.points.size(); ++i)
        if (!grid.points[i].allFinite())
            fail(name, "cannot write: point " + std::to_string(i) + " has a non-finite coordinate");
    for (std::size_t c = 0; c < grid.cells.size(); ++c)
        for (int v : grid.cells[c])
            if (v < 0 || v >= np)
                fail(name, "cannot write: cell " + std::to_string(c) + " refers to point " + std::to_string(v) +
                               ", the grid has " + std::to_string(np) + " points");
    for (const auto* arrays : {&grid.cell_data, &grid.point_data}) {
        const bool cells = arrays == &grid.cell_data;
        const std::string kind = cells ? "cell" : "point";
        for (const CellArray& a : *arrays) {
            if (a.components < 1)
                fail(name, "cannot write: " + kind + " array '" + a.name + "' has " + std::to_string(a.components) +
                               " components");
            const std::size_t expected =
                (cells ? grid.cells.size() : grid.points.size()) * static_cast<std::size_t>(a.components);
            if (a.values.size() != expected)
                fail(name, "cannot write: " + kind + " array '" + a.name + "' has " + std::to_string(a.values.size()) +
                               " values, " + std::to_string(expected) + " expected");
        }
    }
}

} // namespace detail

namespace {

std::string extension_of(const std::filesystem::path& path)
{
    std::string e = detail::lower(path.extension().string());
    if (!e.empty() && e.front() == '.')
        e.erase(0, 1);
    return e;
}

const char* const template_title = "hexmap template; surface ";

HexGrid grid_of(const BlockStructure& b)
{
    HexGrid g;
    g.points = b.points;
    g.cells = b.blocks;
    if (!b.surface_checksum.empty())
        g.title = template_title + b.surface_checksum;
    if (!b.seeds.empty()) {
        CellArray a;
        a.name = "Mesh_Seed";
        a.components = 3;
        a.values.reserve(3 * b.seeds.size());
        for (const Seed& s : b.seeds)
            for (int v : s)
                a.values.push_back(v);
        g.cell_data.push_back(std::move(a));
    }
    return g;
}

} // namespace

TriangleSurface parse_surface(std::string_view bytes, std::string_view format, const std::string& name)
{
    const std::string f = detail::lower(format);
    TriangleSurface s;
    if (f == "stl")
        s = detail::parse_stl(bytes, name);
    else if (f == "obj")
        s = detail::parse_obj(bytes, name);
    else if (f == "ply")
        s = detail::parse_ply(bytes, name);
    else if (f == "vtk")
        s = detail::parse_legacy_surface(bytes, name);
    else
        detail::fail(name, "unknown surface format " + detail::shown(format) +
                               " (expected stl, obj, ply, vtk or vtp)");
    detail::check_surface(s, name);
    return s;
}

TriangleSurface read_surface(const std::filesystem::path& path)
{
    const std::string name = path.string();
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        detail::fail(name, "is a directory, not a surface file");
    const std::string ext = extension_of(path);
    if (ext == "vtp") {
        TriangleSurface s = detail::read_vtp(path);
        detail::check_surface(s, name);
        return s;
    }
    if (ext != "stl" && ext != "obj" && ext != "ply" && ext != "vtk")
        detail::fail(name, "unknown surface file extension " + detail::shown(path.extension().string()) +
                               " (expected .stl, .obj, .ply, .vtk or .vtp)");
    const std::string data = detail::read_file(path);
    return parse_surface(data, ext, name);
}

void write_stl(const std::filesystem::path& path, const TriangleSurface& surface)
{
    const std::string name = path.string();
    const auto np = static_cast<long long>(surface.points.size());
    if (surface.triangles.size() > std::numeric_limits<std::uint32_t>::max())
        detail::fail(name, "cannot write: too many triangles for STL");
    for (std::size_t f = 0; f < surface.triangles.size(); ++f)
        for (int v : surface.triangles[f])
            if (v < 0 || v >= np)
                detail::fail(name, "cannot write: triangle " + std::to_string(f) + " refers to point " +
                                       std::to_string(v) + ", the surface has " + std::to_string(np) + " points");
    std::string out(84 + 50 * surface.triangles.size(), '\0');
    const std::string header = "binary STL written by hexmap";
    std::memcpy(out.data(), header.data(), header.size());
    auto put_u32 = [&out](std::size_t at, std::uint32_t v) {
        for (int i = 0; i < 4; ++i)
            out[at + static_cast<std::size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xffu);
    };
    auto put_f32 = [&](std::size_t at, double v) {
        const auto f = static_cast<float>(v);
        std::uint32_t u = 0;
        std::memcpy(&u, &f, 4);
        put_u32(at, u);
    };
    put_u32(80, static_cast<std::uint32_t>(surface.triangles.size()));
    std::size_t at = 84;
    for (std::size_t f = 0; f < surface.triangles.size(); ++f) {
        const Tri& t = surface.triangles[f];
        Vec3 n = (surface.points[t[1]] - surface.points[t[0]]).cross(surface.points[t[2]] - surface.points[t[0]]);
        const double len = n.norm();
        n = len > 0 && std::isfinite(len) ? Vec3(n / len) : Vec3::Zero();
        for (int k = 0; k < 3; ++k)
            put_f32(at + 4 * static_cast<std::size_t>(k), n[k]);
        for (int c = 0; c < 3; ++c)
            for (int k = 0; k < 3; ++k)
                put_f32(at + 12 + 12 * static_cast<std::size_t>(c) + 4 * static_cast<std::size_t>(k),
                        surface.points[t[c]][k]);
        at += 50;
    }
    write_atomically(path, [&](const std::filesystem::path& tmp) {
        std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
        if (!o)
            detail::fail(name, "cannot open for writing");
        o.write(out.data(), static_cast<std::streamsize>(out.size()));
        o.close();
        if (!o)
            detail::fail(name, "write error");
    });
}

HexGrid parse_legacy_hex_grid(std::string_view bytes, const std::string& name)
{
    return detail::parse_legacy_grid(bytes, name);
}

HexGrid read_hex_grid(const std::filesystem::path& path)
{
    const std::string name = path.string();
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        detail::fail(name, "is a directory, not a block or mesh file");
    const std::string ext = extension_of(path);
    if (ext == "vtk")
        return parse_legacy_hex_grid(detail::read_file(path), name);
    if (ext == "vtu")
        return detail::read_vtu(path);
    detail::fail(name, "unknown hex grid file extension " + detail::shown(path.extension().string()) +
                           " (expected .vtk or .vtu)");
}

BlockStructure read_blocks(const std::filesystem::path& path)
{
    const std::string name = path.string();
    HexGrid g = read_hex_grid(path);
    BlockStructure b;
    b.points = std::move(g.points);
    b.blocks = std::move(g.cells);
    if (g.title.rfind(template_title, 0) == 0) {
        b.surface_checksum = g.title.substr(std::strlen(template_title));
        while (!b.surface_checksum.empty() && std::isspace(static_cast<unsigned char>(b.surface_checksum.back())))
            b.surface_checksum.pop_back();
    }
    for (const CellArray& a : g.cell_data) {
        if (a.name != "Mesh_Seed")
            continue;
        if (a.components != 3)
            detail::fail(name, "Mesh_Seed has " + std::to_string(a.components) + " components, 3 expected");
        if (a.values.size() != 3 * b.blocks.size())
            detail::fail(name, "Mesh_Seed has " + std::to_string(a.values.size()) + " values, " +
                                   std::to_string(3 * b.blocks.size()) + " expected");
        b.seeds.resize(b.blocks.size());
        for (std::size_t i = 0; i < b.blocks.size(); ++i)
            for (std::size_t k = 0; k < 3; ++k) {
                const double v = a.values[3 * i + k];
                if (!(v >= 2))
                    detail::fail(name, "Mesh_Seed of block " + std::to_string(i) + " is " + detail::number_text(v) +
                                           ", node counts must be >= 2");
                if (v != std::floor(v) || v > std::numeric_limits<int>::max())
                    detail::fail(name, "Mesh_Seed of block " + std::to_string(i) + " is " + detail::number_text(v) +
                                           ", node counts must be integers");
                b.seeds[i][k] = static_cast<int>(v);
            }
        break;
    }
    return b;
}

bool is_hex_grid_format(const std::filesystem::path& path)
{
    const std::string ext = extension_of(path);
    return ext == "vtk" || ext == "vtu";
}

void write_hex_grid(const std::filesystem::path& path, const HexGrid& grid)
{
    const std::string name = path.string();
    const std::string ext = extension_of(path);
    if (!is_hex_grid_format(path))
        detail::fail(name, "unknown hex grid file extension " + detail::shown(path.extension().string()) +
                               " (expected .vtk or .vtu)");
    detail::validate_grid_for_writing(grid, name);
    write_atomically(path, [&](const std::filesystem::path& tmp) {
        if (ext == "vtk")
            detail::write_legacy_hex_grid_to(tmp, grid, name);
        else
            detail::write_vtu_to(tmp, grid, name);
    });
}

void write_blocks(const std::filesystem::path& path, const BlockStructure& blocks)
{
    if (!blocks.seeds.empty() && blocks.seeds.size() != blocks.blocks.size())
        detail::fail(path.string(), "cannot write: " + std::to_string(blocks.seeds.size()) + " seeds for " +
                                        std::to_string(blocks.blocks.size()) + " blocks");
    write_hex_grid(path, grid_of(blocks));
}

} // namespace hexmap::io
