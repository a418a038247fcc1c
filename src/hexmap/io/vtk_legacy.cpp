#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>

#include "hexmap/io/io_detail.h"

namespace hexmap::io::detail {
namespace {

/// A cell list as offsets (#cells + 1) into a connectivity array.
struct CellList {
    bool present = false;
    std::vector<std::int64_t> offsets{0};
    std::vector<std::int64_t> conn;
    [[nodiscard]] std::size_t size() const { return offsets.size() - 1; }
};

/// Everything of a legacy file that hexmap uses.
struct LegacyData {
    std::string dataset; // lower case
    bool has_points = false;
    std::vector<Vec3> points;
    CellList cells, polygons, strips;
    bool has_types = false;
    std::vector<std::int64_t> types;
    std::int64_t cell_data_count = -1;
    std::int64_t point_data_count = -1;
    std::vector<CellArray> cell_data;
    std::string title;
};

std::string upper(std::string s)
{
    for (char& ch : s)
        if (ch >= 'a' && ch <= 'z')
            ch = static_cast<char>(ch - 'a' + 'A');
    return s;
}

enum class Kind { bit, i8, u8, i16, u16, i32, u32, i64, u64, f32, f64 };

std::size_t size_of(Kind k)
{
    switch (k) {
    case Kind::bit:
    case Kind::i8:
    case Kind::u8: return 1;
    case Kind::i16:
    case Kind::u16: return 2;
    case Kind::i32:
    case Kind::u32:
    case Kind::f32: return 4;
    case Kind::i64:
    case Kind::u64:
    case Kind::f64: return 8;
    }
    return 1;
}

/// Decodes VTK's %XX escapes in names.
std::string decode_name(std::string_view s)
{
    std::string r;
    for (std::size_t i = 0; i < s.size(); ++i) {
        unsigned v = 0;
        if (s[i] == '%' && i + 2 < s.size()) {
            const auto [p, ec] = std::from_chars(s.data() + i + 1, s.data() + i + 3, v, 16);
            if (ec == std::errc() && p == s.data() + i + 3) {
                r += static_cast<char>(v);
                i += 2;
                continue;
            }
        }
        r += s[i];
    }
    return r;
}

class LegacyParser {
public:
    LegacyParser(std::string_view bytes, const std::string& name) : c_(bytes, name), name_(name) {}

    LegacyData parse()
    {
        header();
        for (;;) {
            const std::string_view t = c_.token();
            if (t.empty())
                break;
            const std::string kw = lower(t);
            if (kw == "points")
                points();
            else if (kw == "cells")
                cell_list(d_.cells, "CELLS");
            else if (kw == "polygons")
                cell_list(d_.polygons, "POLYGONS");
            else if (kw == "triangle_strips")
                cell_list(d_.strips, "TRIANGLE_STRIPS");
            else if (kw == "vertices" || kw == "lines") {
                CellList ignored;
                cell_list(ignored, kw == "lines" ? "LINES" : "VERTICES");
            } else if (kw == "cell_types")
                cell_types();
            else if (kw == "cell_data") {
                if (d_.cell_data_count >= 0)
                    c_.fail("second CELL_DATA section");
                d_.cell_data_count = c_.count("CELL_DATA count");
                attributes(d_.cell_data_count, true);
            } else if (kw == "point_data") {
                if (d_.point_data_count >= 0)
                    c_.fail("second POINT_DATA section");
                d_.point_data_count = c_.count("POINT_DATA count");
                attributes(d_.point_data_count, false);
            } else if (kw == "field")
                field(-1, false);
            else if (kw == "metadata")
                metadata();
            else
                c_.fail("unexpected keyword " + shown(t));
        }
        return std::move(d_);
    }

private:
    Cursor c_;
    const std::string& name_;
    bool binary_ = false;
    LegacyData d_;

    void header()
    {
        const std::string first = lower(c_.line());
        const std::string magic = "# vtk datafile version";
        if (first.compare(0, magic.size(), magic) != 0)
            c_.fail_plain("not a legacy VTK file (no '# vtk DataFile Version' line)");
        Cursor v(std::string_view(first).substr(magic.size()), name_);
        const double version = v.number("version number");
        if (!(version >= 1.0 && version < 6.0))
            c_.fail_plain("legacy VTK version " + std::to_string(version) + " is not supported (1.0 to 5.1 are)");
        if (c_.at_end())
            c_.fail_plain("truncated: no title line");
        d_.title = std::string(c_.line());
        const std::string mode = lower(c_.expect_token("ASCII or BINARY"));
        if (mode == "binary")
            binary_ = true;
        else if (mode != "ascii")
            c_.fail("ASCII or BINARY expected, found " + shown(mode));
        if (lower(c_.expect_token("DATASET")) != "dataset")
            c_.fail("DATASET expected");
        d_.dataset = lower(c_.expect_token("dataset type"));
        if (d_.dataset != "polydata" && d_.dataset != "unstructured_grid")
            c_.fail_plain("dataset type " + upper(d_.dataset) + " is not supported (POLYDATA or UNSTRUCTURED_GRID are)");
    }

    /// Consumes the line break after a section header, where binary data begins.
    void end_header_line()
    {
        if (binary_)
            c_.skip_line();
    }

    Kind kind_of(std::string_view type)
    {
        const std::string t = lower(type);
        if (t == "bit") return Kind::bit;
        if (t == "char" || t == "signed_char" || t == "vtktypeint8") return Kind::i8;
        if (t == "unsigned_char" || t == "vtktypeuint8") return Kind::u8;
        if (t == "short" || t == "vtktypeint16") return Kind::i16;
        if (t == "unsigned_short" || t == "vtktypeuint16") return Kind::u16;
        if (t == "int" || t == "vtkidtype" || t == "vtktypeint32") return Kind::i32;
        if (t == "unsigned_int" || t == "vtktypeuint32") return Kind::u32;
        if (t == "long" || t == "vtktypeint64") return Kind::i64;
        if (t == "unsigned_long" || t == "vtktypeuint64") return Kind::u64;
        if (t == "float" || t == "vtktypefloat32") return Kind::f32;
        if (t == "double" || t == "vtktypefloat64") return Kind::f64;
        c_.fail("unsupported data type " + shown(type));
    }

    /// Reads `count` values of `type` (the section header line must be consumed up to its end).
    std::vector<double> values(std::string_view type, std::int64_t count, const char* what)
    {
        const Kind k = kind_of(type);
        end_header_line();
        std::vector<double> v;
        if (!binary_) {
            // Each ASCII value takes at least one character and one separator.
            if (static_cast<std::uint64_t>(count) > (c_.remaining() + 1) / 2)
                c_.fail_plain(std::string("truncated: ") + what + " needs " + std::to_string(count) +
                              " values, the file cannot hold them");
            v.resize(static_cast<std::size_t>(count));
            const std::string item = std::string(what) + " value";
            for (double& x : v)
                x = c_.number(item.c_str());
        } else if (k == Kind::bit) {
            const auto n = static_cast<std::size_t>(count);
            const std::string_view b = c_.bytes((n + 7) / 8, what);
            v.resize(n);
            for (std::size_t i = 0; i < n; ++i)
                v[i] = (static_cast<unsigned char>(b[i / 8]) >> (7 - i % 8)) & 1u;
        } else {
            const std::size_t sz = size_of(k);
            if (static_cast<std::uint64_t>(count) > c_.remaining() / sz)
                c_.fail_plain(std::string("truncated: ") + what + " needs " + std::to_string(count) + " values of " +
                              std::to_string(sz) + " bytes, " + std::to_string(c_.remaining()) + " bytes left");
            const auto n = static_cast<std::size_t>(count);
            const char* p = c_.bytes(n * sz, what).data();
            v.resize(n);
            for (std::size_t i = 0; i < n; ++i, p += sz) {
                switch (k) {
                case Kind::i8: v[i] = load<std::int8_t>(p, true); break;
                case Kind::u8: v[i] = load<std::uint8_t>(p, true); break;
                case Kind::i16: v[i] = load<std::int16_t>(p, true); break;
                case Kind::u16: v[i] = load<std::uint16_t>(p, true); break;
                case Kind::i32: v[i] = load<std::int32_t>(p, true); break;
                case Kind::u32: v[i] = load<std::uint32_t>(p, true); break;
                case Kind::i64: v[i] = static_cast<double>(load<std::int64_t>(p, true)); break;
                case Kind::u64: v[i] = static_cast<double>(load<std::uint64_t>(p, true)); break;
                case Kind::f32: v[i] = load<float>(p, true); break;
                case Kind::f64: v[i] = load<double>(p, true); break;
                case Kind::bit: break;
                }
            }
        }
        if (lower(c_.peek_token()) == "metadata") {
            c_.token();
            metadata();
        }
        return v;
    }

    /// Values that must be integers (connectivity, offsets, cell types).
    std::vector<std::int64_t> integers(std::string_view type, std::int64_t count, const char* what)
    {
        const std::vector<double> v = values(type, count, what);
        std::vector<std::int64_t> r(v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
            if (!(std::abs(v[i]) < 9.0e15) || v[i] != std::floor(v[i]))
                c_.fail_plain(std::string(what) + " value " + std::to_string(i) + " is not an integer");
            r[i] = static_cast<std::int64_t>(v[i]);
        }
        return r;
    }

    /// A METADATA block runs to the next empty line.
    void metadata()
    {
        c_.skip_line();
        while (!c_.at_end()) {
            const std::string_view l = c_.line();
            if (l.find_first_not_of(" \t\r\f\v") == std::string_view::npos)
                break;
        }
    }

    void points()
    {
        if (d_.has_points)
            c_.fail("second POINTS section");
        const std::int64_t n = c_.count("number of points");
        const std::string_view type = c_.expect_token("point data type");
        const std::vector<double> v = values(type, checked_mul(n, 3, name_, "POINTS count"), "POINTS");
        d_.points.resize(static_cast<std::size_t>(n));
        for (std::size_t i = 0; i < d_.points.size(); ++i) {
            d_.points[i] = Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
            if (!d_.points[i].allFinite())
                c_.fail_plain("point " + std::to_string(i) + " has a non-finite coordinate");
        }
        d_.has_points = true;
    }

    void cell_list(CellList& out, const char* section)
    {
        if (out.present)
            c_.fail(std::string("second ") + section + " section");
        out.present = true;
        const std::int64_t a = c_.count("cell count");
        const std::int64_t b = c_.count("cell list size");
        const std::size_t saved = c_.pos();
        if (lower(c_.token()) == "offsets") {
            // Version 5 layout: a = #offsets (#cells + 1), b = connectivity size.
            const std::string_view ot = c_.expect_token("OFFSETS data type");
            std::vector<std::int64_t> off = integers(ot, a, "OFFSETS");
            if (lower(c_.expect_token("CONNECTIVITY")) != "connectivity")
                c_.fail("CONNECTIVITY expected");
            const std::string_view ct = c_.expect_token("CONNECTIVITY data type");
            out.conn = integers(ct, b, "CONNECTIVITY");
            if (off.empty()) {
                if (b != 0)
                    c_.fail_plain(std::string(section) + " has no offsets but " + std::to_string(b) + " connectivity entries");
                off.push_back(0);
            }
            if (off.front() != 0 || off.back() != b)
                c_.fail_plain(std::string(section) + " offsets must run from 0 to " + std::to_string(b));
            for (std::size_t i = 1; i < off.size(); ++i)
                if (off[i] < off[i - 1])
                    c_.fail_plain(std::string(section) + " offsets decrease at cell " + std::to_string(i - 1));
            out.offsets = std::move(off);
            return;
        }
        c_.set_pos(saved);
        // Classic layout: a cells, b integers "n id1 ... idn" in all.
        const std::vector<std::int64_t> v = integers("int", b, section);
        if (static_cast<std::uint64_t>(a) > v.size())
            c_.fail_plain(std::string(section) + " says " + std::to_string(a) + " cells in " + std::to_string(b) + " integers");
        out.offsets.clear();
        out.offsets.reserve(static_cast<std::size_t>(a) + 1);
        out.offsets.push_back(0);
        out.conn.reserve(v.size() - static_cast<std::size_t>(a));
        std::size_t k = 0;
        for (std::int64_t i = 0; i < a; ++i) {
            if (k >= v.size())
                c_.fail_plain(std::string(section) + " list ends at cell " + std::to_string(i) + " of " + std::to_string(a));
            const std::int64_t n = v[k++];
            if (n < 0 || static_cast<std::uint64_t>(n) > v.size() - k)
                c_.fail_plain(std::string(section) + ": cell " + std::to_string(i) + " has an invalid point count " +
                              std::to_string(n));
            out.conn.insert(out.conn.end(), v.begin() + static_cast<std::ptrdiff_t>(k),
                            v.begin() + static_cast<std::ptrdiff_t>(k + static_cast<std::size_t>(n)));
            k += static_cast<std::size_t>(n);
            out.offsets.push_back(static_cast<std::int64_t>(out.conn.size()));
        }
        if (k != v.size())
            c_.fail_plain(std::string(section) + " size is " + std::to_string(b) + " but its " + std::to_string(a) +
                          " cells use " + std::to_string(k) + " integers");
    }

    void cell_types()
    {
        if (d_.has_types)
            c_.fail("second CELL_TYPES section");
        const std::int64_t n = c_.count("number of cell types");
        d_.types = integers("int", n, "CELL_TYPES");
        d_.has_types = true;
    }

    void keep(bool keep_it, std::string_view name, std::int64_t comps, std::vector<double> v)
    {
        if (!keep_it)
            return;
        CellArray a;
        a.name = decode_name(name);
        a.components = static_cast<int>(comps);
        a.values = std::move(v);
        d_.cell_data.push_back(std::move(a));
    }

    /// Attribute arrays of CELL_DATA / POINT_DATA with `n` tuples; kept if `keep_it`.
    void attributes(std::int64_t n, bool keep_it)
    {
        for (;;) {
            const std::string kw = lower(c_.peek_token());
            if (kw == "scalars") {
                c_.token();
                const std::string_view nm = c_.expect_token("array name");
                const std::string_view type = c_.expect_token("data type");
                std::int64_t comps = 1;
                if (c_.line_has_token()) {
                    comps = c_.integer("number of components");
                    if (comps < 1 || comps > 4)
                        c_.fail("SCALARS must have 1 to 4 components, not " + std::to_string(comps));
                }
                if (lower(c_.peek_token()) == "lookup_table") {
                    c_.token();
                    c_.expect_token("lookup table name");
                }
                keep(keep_it, nm, comps, values(type, checked_mul(n, comps, name_, "SCALARS size"), "SCALARS"));
            } else if (kw == "color_scalars") {
                c_.token();
                const std::string_view nm = c_.expect_token("array name");
                const std::int64_t comps = c_.count("number of values");
                if (comps < 1 || comps > 4)
                    c_.fail("COLOR_SCALARS must have 1 to 4 values, not " + std::to_string(comps));
                std::vector<double> v = values(binary_ ? "unsigned_char" : "float", n * comps, "COLOR_SCALARS");
                if (binary_)
                    for (double& x : v)
                        x /= 255.0;
                keep(keep_it, nm, comps, std::move(v));
            } else if (kw == "lookup_table") {
                c_.token();
                c_.expect_token("lookup table name");
                const std::int64_t size = c_.count("lookup table size");
                values(binary_ ? "unsigned_char" : "float", checked_mul(size, 4, name_, "LOOKUP_TABLE size"), "LOOKUP_TABLE");
            } else if (kw == "vectors" || kw == "normals" || kw == "tensors" || kw == "tensors6" ||
                       kw == "global_ids" || kw == "pedigree_ids") {
                c_.token();
                const std::int64_t comps = kw == "tensors" ? 9 : kw == "tensors6" ? 6 : (kw == "global_ids" || kw == "pedigree_ids") ? 1 : 3;
                const std::string_view nm = c_.expect_token("array name");
                const std::string_view type = c_.expect_token("data type");
                keep(keep_it, nm, comps, values(type, checked_mul(n, comps, name_, "array size"), "attribute"));
            } else if (kw == "texture_coordinates") {
                c_.token();
                const std::string_view nm = c_.expect_token("array name");
                const std::int64_t comps = c_.integer("dimension");
                if (comps < 1 || comps > 3)
                    c_.fail("TEXTURE_COORDINATES dimension must be 1 to 3");
                const std::string_view type = c_.expect_token("data type");
                keep(keep_it, nm, comps, values(type, checked_mul(n, comps, name_, "array size"), "TEXTURE_COORDINATES"));
            } else if (kw == "field") {
                c_.token();
                field(n, keep_it);
            } else if (kw == "metadata") {
                c_.token();
                metadata();
            } else {
                return;
            }
        }
    }

    /// FIELD name #arrays, then per array: name #components #tuples type, values.
    void field(std::int64_t n, bool keep_it)
    {
        c_.expect_token("field name");
        const std::int64_t arrays = c_.count("number of field arrays");
        for (std::int64_t i = 0; i < arrays; ++i) {
            const std::string_view nm = c_.expect_token("field array name");
            if (nm == "NULL_ARRAY")
                continue;
            const std::int64_t comps = c_.count("number of components");
            const std::int64_t tuples = c_.count("number of tuples");
            const std::string_view type = c_.expect_token("data type");
            const std::string lt = lower(type);
            if (lt == "string" || lt == "utf8_string" || lt == "variant")
                c_.fail("field array " + shown(nm) + " has type " + lt + ", which is not supported");
            if (comps < 1)
                c_.fail("field array " + shown(nm) + " has " + std::to_string(comps) + " components");
            if (keep_it && tuples != n)
                c_.fail("field array " + shown(nm) + " has " + std::to_string(tuples) + " tuples, CELL_DATA says " +
                        std::to_string(n));
            std::vector<double> v = values(type, checked_mul(comps, tuples, name_, "field array size"), "field array");
            if (comps > std::numeric_limits<int>::max())
                c_.fail("too many components");
            keep(keep_it, nm, comps, std::move(v));
        }
    }
};

void check_connectivity(const CellList& l, std::size_t npoints, const std::string& name, const char* what)
{
    for (std::size_t i = 0; i < l.size(); ++i)
        for (auto k = l.offsets[i]; k < l.offsets[i + 1]; ++k) {
            const std::int64_t v = l.conn[static_cast<std::size_t>(k)];
            if (v < 0 || static_cast<std::uint64_t>(v) >= npoints)
                fail(name, std::string(what) + " " + std::to_string(i) + " refers to point " + std::to_string(v) +
                               ", the file has " + std::to_string(npoints) + " points");
        }
}

void check_common(const LegacyData& d, const std::string& name)
{
    if (!d.has_points)
        fail(name, "has no POINTS section");
    if (d.points.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
        fail(name, "too many points");
    if (d.point_data_count >= 0 && static_cast<std::size_t>(d.point_data_count) != d.points.size())
        fail(name, "POINT_DATA has " + std::to_string(d.point_data_count) + " tuples, the file has " +
                       std::to_string(d.points.size()) + " points");
}

/// Fan-triangulates polygon `i` of `l` into `s`.
void add_polygon(TriangleSurface& s, const CellList& l, std::size_t i, const std::string& name, const char* what)
{
    const auto b = static_cast<std::size_t>(l.offsets[i]);
    const auto e = static_cast<std::size_t>(l.offsets[i + 1]);
    if (e - b < 3)
        fail(name, std::string(what) + " " + std::to_string(i) + " has " + std::to_string(e - b) + " points, at least 3 expected");
    for (std::size_t k = b + 1; k + 1 < e; ++k)
        s.triangles.push_back({static_cast<int>(l.conn[b]), static_cast<int>(l.conn[k]), static_cast<int>(l.conn[k + 1])});
}

void add_strip(TriangleSurface& s, const CellList& l, std::size_t i)
{
    const auto b = static_cast<std::size_t>(l.offsets[i]);
    const auto e = static_cast<std::size_t>(l.offsets[i + 1]);
    for (std::size_t k = b; k + 2 < e; ++k) {
        const int p0 = static_cast<int>(l.conn[k]), p1 = static_cast<int>(l.conn[k + 1]), p2 = static_cast<int>(l.conn[k + 2]);
        if ((k - b) % 2 == 0)
            s.triangles.push_back({p0, p1, p2});
        else
            s.triangles.push_back({p1, p0, p2});
    }
}

void check_types(const LegacyData& d, const std::string& name)
{
    if (!d.cells.present)
        fail(name, "has no CELLS section");
    if (!d.has_types)
        fail(name, "has no CELL_TYPES section");
    if (d.types.size() != d.cells.size())
        fail(name, "CELL_TYPES has " + std::to_string(d.types.size()) + " entries for " + std::to_string(d.cells.size()) +
                       " cells");
}

} // namespace

TriangleSurface parse_legacy_surface(std::string_view bytes, const std::string& name)
{
    const LegacyData d = LegacyParser(bytes, name).parse();
    check_common(d, name);
    TriangleSurface s;
    s.points = d.points;
    if (d.dataset == "polydata") {
        check_connectivity(d.polygons, d.points.size(), name, "polygon");
        check_connectivity(d.strips, d.points.size(), name, "triangle strip");
        for (std::size_t i = 0; i < d.polygons.size(); ++i)
            add_polygon(s, d.polygons, i, name, "polygon");
        for (std::size_t i = 0; i < d.strips.size(); ++i)
            add_strip(s, d.strips, i);
        return s;
    }
    check_types(d, name);
    check_connectivity(d.cells, d.points.size(), name, "cell");
    for (std::size_t i = 0; i < d.cells.size(); ++i) {
        const std::int64_t t = d.types[i];
        if (t == 5 || t == 7 || t == 9)
            add_polygon(s, d.cells, i, name, "cell");
        else if (t == 6)
            add_strip(s, d.cells, i);
        else if (t < 1 || t > 4)
            fail(name, "cell " + std::to_string(i) + " is VTK type " + std::to_string(t) + " (" + vtk_cell_type_name(t) +
                           "), a surface needs triangles, quads or polygons");
    }
    return s;
}

HexGrid parse_legacy_grid(std::string_view bytes, const std::string& name)
{
    LegacyData d = LegacyParser(bytes, name).parse();
    if (d.dataset != "unstructured_grid")
        fail(name, "dataset is " + upper(d.dataset) + ", an UNSTRUCTURED_GRID of hexahedra is expected");
    check_common(d, name);
    check_types(d, name);
    if (d.cells.size() == 0)
        fail(name, "holds no hexahedron");
    if (d.cell_data_count >= 0 && static_cast<std::size_t>(d.cell_data_count) != d.cells.size())
        fail(name, "CELL_DATA has " + std::to_string(d.cell_data_count) + " tuples, the file has " +
                       std::to_string(d.cells.size()) + " cells");
    for (std::size_t i = 0; i < d.cells.size(); ++i) {
        const std::int64_t t = d.types[i];
        if (t != 12)
            fail(name, "cell " + std::to_string(i) + " is VTK type " + std::to_string(t) + " (" + vtk_cell_type_name(t) +
                           "), only hexahedra (12) are supported");
        const std::int64_t n = d.cells.offsets[i + 1] - d.cells.offsets[i];
        if (n != 8)
            fail(name, "cell " + std::to_string(i) + " is a hexahedron with " + std::to_string(n) + " points, 8 expected");
    }
    check_connectivity(d.cells, d.points.size(), name, "cell");
    HexGrid g;
    g.points = std::move(d.points);
    g.cells.resize(d.cells.size());
    for (std::size_t i = 0; i < g.cells.size(); ++i)
        for (std::size_t k = 0; k < 8; ++k)
            g.cells[i][k] = static_cast<int>(d.cells.conn[8 * i + k]);
    g.cell_data = std::move(d.cell_data);
    g.title = std::move(d.title);
    return g;
}

namespace {

void append_double(std::string& out, double v)
{
    char buf[32];
    const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, ec == std::errc() ? p : buf);
}

std::string encode_name(const std::string& s, std::size_t index)
{
    if (s.empty())
        return "unnamed_" + std::to_string(index);
    std::string r;
    static const char* hex = "0123456789ABCDEF";
    for (const char ch : s) {
        const auto c = static_cast<unsigned char>(ch);
        if (c <= ' ' || c >= 0x7f || c == '"' || c == '%') {
            r += '%';
            r += hex[c >> 4];
            r += hex[c & 15];
        } else {
            r += ch;
        }
    }
    return r;
}

/// Appends a CELL_DATA or POINT_DATA section of `arrays` (`tuples` each) as FIELD data.
void append_field_data(std::string& out, const char* section, std::size_t tuples, const std::vector<CellArray>& arrays)
{
    if (arrays.empty())
        return;
    out += std::string(section) + " " + std::to_string(tuples) + "\n";
    out += "FIELD FieldData " + std::to_string(arrays.size()) + "\n";
    for (std::size_t k = 0; k < arrays.size(); ++k) {
        const CellArray& a = arrays[k];
        const bool as_int = write_as_int(a);
        out += encode_name(a.name, k) + " " + std::to_string(a.components) + " " + std::to_string(tuples) +
               (as_int ? " int\n" : " double\n");
        const auto comps = static_cast<std::size_t>(a.components);
        for (std::size_t i = 0; i < a.values.size(); ++i) {
            if (as_int)
                out += std::to_string(static_cast<long long>(a.values[i]));
            else
                append_double(out, a.values[i]);
            out += (i + 1) % comps == 0 ? '\n' : ' ';
        }
    }
}

} // namespace

void write_legacy_hex_grid_to(const std::filesystem::path& path, const HexGrid& grid, const std::string& name)
{
    for (const auto* arrays : {&grid.cell_data, &grid.point_data})
        for (const CellArray& a : *arrays)
            for (std::size_t i = 0; i < a.values.size(); ++i)
                if (!std::isfinite(a.values[i]))
                    fail(name, std::string("cannot write: ") + (arrays == &grid.cell_data ? "cell" : "point") +
                                   " array '" + a.name + "' has a non-finite value at " +
                                   (arrays == &grid.cell_data ? "cell " : "point ") +
                                   std::to_string(i / static_cast<std::size_t>(a.components)) +
                                   " (legacy VTK readers cannot read it; use .vtu)");
    std::string out;
    out.reserve(64 + grid.points.size() * 60 + grid.cells.size() * 80);
    // The title is one line of at most 255 characters.
    std::string title = grid.title.empty() ? std::string("hexmap") : grid.title.substr(0, 255);
    for (char& ch : title)
        if (ch == '\n' || ch == '\r')
            ch = ' ';
    out += "# vtk DataFile Version 4.2\n" + title + "\nASCII\nDATASET UNSTRUCTURED_GRID\n";
    out += "POINTS " + std::to_string(grid.points.size()) + " double\n";
    for (const Vec3& p : grid.points) {
        for (int k = 0; k < 3; ++k) {
            append_double(out, p[k]);
            out += k < 2 ? ' ' : '\n';
        }
    }
    out += "CELLS " + std::to_string(grid.cells.size()) + " " + std::to_string(9 * grid.cells.size()) + "\n";
    for (const Hex& h : grid.cells) {
        out += '8';
        for (int v : h) {
            out += ' ';
            out += std::to_string(v);
        }
        out += '\n';
    }
    out += "CELL_TYPES " + std::to_string(grid.cells.size()) + "\n";
    for (std::size_t i = 0; i < grid.cells.size(); ++i)
        out += "12\n";
    append_field_data(out, "CELL_DATA", grid.cells.size(), grid.cell_data);
    append_field_data(out, "POINT_DATA", grid.points.size(), grid.point_data);
    std::ofstream o(path, std::ios::binary | std::ios::trunc);
    if (!o)
        fail(name, "cannot open for writing");
    o.write(out.data(), static_cast<std::streamsize>(out.size()));
    o.close();
    if (!o)
        fail(name, "write error");
}

} // namespace hexmap::io::detail
