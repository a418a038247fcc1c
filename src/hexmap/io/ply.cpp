#include <algorithm>
#include <cmath>
#include <limits>

#include "hexmap/io/io_detail.h"

namespace hexmap::io::detail {
namespace {

enum class Type { i8, u8, i16, u16, i32, u32, f32, f64 };

bool type_of(std::string_view t, Type& out)
{
    static const std::pair<std::string_view, Type> table[] = {
        {"char", Type::i8},     {"int8", Type::i8},    {"uchar", Type::u8},   {"uint8", Type::u8},
        {"short", Type::i16},   {"int16", Type::i16},  {"ushort", Type::u16}, {"uint16", Type::u16},
        {"int", Type::i32},     {"int32", Type::i32},  {"uint", Type::u32},   {"uint32", Type::u32},
        {"float", Type::f32},   {"float32", Type::f32}, {"double", Type::f64}, {"float64", Type::f64},
    };
    for (const auto& [n, ty] : table)
        if (t == n) {
            out = ty;
            return true;
        }
    return false;
}

std::size_t size_of(Type t)
{
    switch (t) {
    case Type::i8:
    case Type::u8: return 1;
    case Type::i16:
    case Type::u16: return 2;
    case Type::i32:
    case Type::u32:
    case Type::f32: return 4;
    case Type::f64: return 8;
    }
    return 1;
}

struct Property {
    std::string name;
    Type type = Type::f32;
    bool list = false;
    Type count_type = Type::u8;
};

struct Element {
    std::string name;
    std::int64_t count = 0;
    std::vector<Property> props;
};

enum class Format { ascii, little, big };

/// Reads scalar values of the body in the file's format.
class BodyReader {
public:
    BodyReader(Cursor& c, Format f) : c_(c), f_(f) {}

    double scalar(Type t, const char* what)
    {
        if (f_ == Format::ascii)
            return c_.number(what);
        const bool big = f_ == Format::big;
        const char* p = c_.bytes(size_of(t), what).data();
        switch (t) {
        case Type::i8: return load<std::int8_t>(p, big);
        case Type::u8: return load<std::uint8_t>(p, big);
        case Type::i16: return load<std::int16_t>(p, big);
        case Type::u16: return load<std::uint16_t>(p, big);
        case Type::i32: return load<std::int32_t>(p, big);
        case Type::u32: return load<std::uint32_t>(p, big);
        case Type::f32: return load<float>(p, big);
        case Type::f64: return load<double>(p, big);
        }
        return 0;
    }

    std::int64_t list_count(Type t)
    {
        const double v = scalar(t, "list count");
        if (!(v >= 0) || v != std::floor(v) || v > static_cast<double>(c_.data().size()))
            c_.fail_plain("invalid list count " + number_text(v));
        return static_cast<std::int64_t>(v);
    }

    void skip_list(const Property& p)
    {
        const std::int64_t n = list_count(p.count_type);
        if (f_ == Format::ascii) {
            for (std::int64_t i = 0; i < n; ++i)
                scalar(p.type, "list item");
        } else {
            c_.bytes(static_cast<std::size_t>(n) * size_of(p.type), "list");
        }
    }

private:
    Cursor& c_;
    Format f_;
};

} // namespace

TriangleSurface parse_ply(std::string_view bytes, const std::string& name)
{
    Cursor c(bytes, name);
    if (lower(c.line()) != "ply")
        c.fail_plain("not a PLY file (first line is not 'ply')");
    Format format = Format::ascii;
    bool have_format = false;
    std::vector<Element> elements;
    for (;;) {
        if (c.at_end())
            c.fail_plain("truncated PLY header (no 'end_header')");
        Cursor l(c.line(), name);
        const std::string_view kw = l.token();
        if (kw.empty() || kw == "comment" || kw == "obj_info")
            continue;
        if (kw == "end_header")
            break;
        if (kw == "format") {
            const std::string_view f = l.token();
            if (f == "ascii")
                format = Format::ascii;
            else if (f == "binary_little_endian")
                format = Format::little;
            else if (f == "binary_big_endian")
                format = Format::big;
            else
                c.fail("unknown PLY format " + shown(f));
            have_format = true;
        } else if (kw == "element") {
            Element e;
            e.name = std::string(l.expect_token("element name"));
            e.count = l.integer("element count");
            // Every element with a property takes at least one byte, so this bounds a lying count.
            if (e.count < 0 || static_cast<std::uint64_t>(e.count) > bytes.size())
                c.fail("element " + shown(e.name) + " count " + std::to_string(e.count) + " does not fit in the file size");
            elements.push_back(std::move(e));
        } else if (kw == "property") {
            if (elements.empty())
                c.fail("property before any element");
            Property p;
            std::string_view t = l.expect_token("property type");
            if (t == "list") {
                p.list = true;
                if (!type_of(l.expect_token("list count type"), p.count_type))
                    c.fail("unknown list count type");
                t = l.expect_token("list item type");
            }
            if (!type_of(t, p.type))
                c.fail("unknown property type " + shown(t));
            p.name = std::string(l.expect_token("property name"));
            elements.back().props.push_back(std::move(p));
        } else {
            c.fail("unknown PLY header keyword " + shown(kw));
        }
    }
    if (!have_format)
        c.fail_plain("PLY header has no 'format' line");

    TriangleSurface s;
    std::vector<std::int64_t> corners;
    BodyReader r(c, format);
    std::int64_t vertex_count = -1;
    for (const Element& e : elements) {
        if (e.props.empty())
            continue;
        if (e.name == "vertex") {
            int ix = -1, iy = -1, iz = -1;
            for (std::size_t k = 0; k < e.props.size(); ++k) {
                const Property& p = e.props[k];
                if (p.list)
                    continue;
                if (p.name == "x")
                    ix = static_cast<int>(k);
                else if (p.name == "y")
                    iy = static_cast<int>(k);
                else if (p.name == "z")
                    iz = static_cast<int>(k);
            }
            if (ix < 0 || iy < 0 || iz < 0)
                c.fail_plain("element 'vertex' lacks an x, y or z property");
            vertex_count = e.count;
            s.points.reserve(static_cast<std::size_t>(std::min<std::int64_t>(e.count, static_cast<std::int64_t>(c.remaining() / 2))));
            for (std::int64_t i = 0; i < e.count; ++i) {
                Vec3 p = Vec3::Zero();
                for (std::size_t k = 0; k < e.props.size(); ++k) {
                    if (e.props[k].list) {
                        r.skip_list(e.props[k]);
                        continue;
                    }
                    const double v = r.scalar(e.props[k].type, "vertex property");
                    if (static_cast<int>(k) == ix)
                        p[0] = v;
                    else if (static_cast<int>(k) == iy)
                        p[1] = v;
                    else if (static_cast<int>(k) == iz)
                        p[2] = v;
                }
                if (!p.allFinite())
                    c.fail_plain("vertex " + std::to_string(i) + " has a non-finite coordinate");
                s.points.push_back(p);
            }
        } else if (e.name == "face") {
            int iv = -1;
            for (std::size_t k = 0; k < e.props.size(); ++k)
                if (e.props[k].list && (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index"))
                    iv = static_cast<int>(k);
            if (iv < 0)
                c.fail_plain("element 'face' has no list property 'vertex_indices'");
            std::vector<std::int64_t> poly;
            for (std::int64_t i = 0; i < e.count; ++i) {
                for (std::size_t k = 0; k < e.props.size(); ++k) {
                    const Property& p = e.props[k];
                    if (static_cast<int>(k) != iv) {
                        if (p.list)
                            r.skip_list(p);
                        else
                            r.scalar(p.type, "face property");
                        continue;
                    }
                    const std::int64_t n = r.list_count(p.count_type);
                    if (n < 3)
                        c.fail_plain("face " + std::to_string(i) + " has " + std::to_string(n) + " vertices");
                    if (format != Format::ascii && static_cast<std::size_t>(n) * size_of(p.type) > c.remaining())
                        c.fail_plain("truncated: face " + std::to_string(i) + " needs " + std::to_string(n) + " indices");
                    poly.clear();
                    for (std::int64_t j = 0; j < n; ++j) {
                        const double v = r.scalar(p.type, "vertex index");
                        if (!(v >= 0) || v != std::floor(v) || v > static_cast<double>(std::numeric_limits<int>::max()))
                            c.fail_plain("face " + std::to_string(i) + " has an invalid vertex index " + number_text(v));
                        poly.push_back(static_cast<std::int64_t>(v));
                    }
                    for (std::size_t j = 1; j + 1 < poly.size(); ++j) {
                        corners.push_back(poly[0]);
                        corners.push_back(poly[j]);
                        corners.push_back(poly[j + 1]);
                    }
                }
            }
        } else {
            const bool fixed = format != Format::ascii &&
                               std::none_of(e.props.begin(), e.props.end(), [](const Property& p) { return p.list; });
            if (fixed) {
                std::size_t size = 0;
                for (const Property& p : e.props)
                    size += size_of(p.type);
                const std::int64_t total = checked_mul(e.count, static_cast<std::int64_t>(size), name, "element size");
                if (static_cast<std::uint64_t>(total) > c.remaining())
                    c.fail_plain("truncated: element " + shown(e.name) + " needs " + std::to_string(total) + " bytes, " +
                                 std::to_string(c.remaining()) + " left");
                c.bytes(static_cast<std::size_t>(total), "element");
            } else {
                for (std::int64_t i = 0; i < e.count; ++i)
                    for (const Property& p : e.props) {
                        if (p.list)
                            r.skip_list(p);
                        else
                            r.scalar(p.type, "property");
                    }
            }
        }
    }
    if (vertex_count < 0)
        c.fail_plain("PLY file has no 'vertex' element");
    s.triangles.reserve(corners.size() / 3);
    for (std::size_t t = 0; t + 2 < corners.size(); t += 3) {
        Tri tri{};
        for (std::size_t k = 0; k < 3; ++k) {
            if (corners[t + k] >= vertex_count)
                c.fail_plain("face refers to vertex " + std::to_string(corners[t + k]) + ", the file has " +
                             std::to_string(vertex_count) + " vertices");
            tri[k] = static_cast<int>(corners[t + k]);
        }
        s.triangles.push_back(tri);
    }
    return s;
}

} // namespace hexmap::io::detail
