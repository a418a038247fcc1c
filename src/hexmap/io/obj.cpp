#include <cmath>
#include <limits>

#include "hexmap/io/io_detail.h"

namespace hexmap::io::detail {
namespace {

/// Splits a line into whitespace-separated fields.
std::vector<std::string_view> fields(std::string_view line)
{
    std::vector<std::string_view> r;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == '\f' || line[i] == '\v'))
            ++i;
        const std::size_t b = i;
        while (i < line.size() && !(line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == '\f' || line[i] == '\v'))
            ++i;
        if (i > b)
            r.push_back(line.substr(b, i - b));
    }
    return r;
}

[[noreturn]] void fail_at(const std::string& name, std::size_t line_no, const std::string& what)
{
    fail(name, "line " + std::to_string(line_no) + ": " + what);
}

} // namespace

TriangleSurface parse_obj(std::string_view bytes, const std::string& name)
{
    TriangleSurface s;
    // Positive indices may refer to vertices defined later; they are checked at the end.
    std::vector<std::int64_t> corners;    // 0-based, 3 per triangle
    std::vector<std::size_t> corner_line; // line of each triangle, for messages
    std::vector<std::int64_t> face;
    std::size_t pos = 0;
    std::size_t line_no = 0;
    while (pos < bytes.size()) {
        ++line_no;
        std::size_t end = bytes.find('\n', pos);
        if (end == std::string_view::npos)
            end = bytes.size();
        const std::string_view line = bytes.substr(pos, end - pos);
        pos = end + 1;
        const std::vector<std::string_view> f = fields(line);
        if (f.empty() || f[0].front() == '#')
            continue;
        if (f[0] == "v") {
            if (f.size() < 4)
                fail_at(name, line_no, "vertex with " + std::to_string(f.size() - 1) + " coordinates, 3 expected");
            Vec3 p;
            for (int k = 0; k < 3; ++k) {
                double v = 0;
                if (!parse_double(f[static_cast<std::size_t>(k) + 1], v))
                    fail_at(name, line_no, "coordinate expected, found " + shown(f[static_cast<std::size_t>(k) + 1]));
                if (!std::isfinite(v))
                    fail_at(name, line_no, "vertex has a non-finite coordinate");
                p[k] = v;
            }
            s.points.push_back(p);
        } else if (f[0] == "f" || f[0] == "fo") {
            if (f.size() < 4)
                fail_at(name, line_no, "face with " + std::to_string(f.size() - 1) + " vertices, at least 3 expected");
            face.clear();
            for (std::size_t k = 1; k < f.size(); ++k) {
                const std::string_view ref = f[k];
                const std::size_t slash = ref.find('/');
                const std::string_view vi = ref.substr(0, slash);
                std::int64_t idx = 0;
                if (!parse_int(vi, idx) || idx == 0)
                    fail_at(name, line_no, "vertex index expected, found " + shown(ref));
                if (slash != std::string_view::npos) {
                    // v/vt, v/vt/vn or v//vn: the texture and normal indices must be integers or empty.
                    std::string_view rest = ref.substr(slash + 1);
                    int parts = 0;
                    for (;;) {
                        const std::size_t s2 = rest.find('/');
                        const std::string_view part = rest.substr(0, s2);
                        std::int64_t dummy = 0;
                        if (!part.empty() && !parse_int(part, dummy))
                            fail_at(name, line_no, "malformed face vertex " + shown(ref));
                        if (++parts > 2)
                            fail_at(name, line_no, "malformed face vertex " + shown(ref));
                        if (s2 == std::string_view::npos)
                            break;
                        rest = rest.substr(s2 + 1);
                    }
                }
                if (idx < 0) {
                    idx += static_cast<std::int64_t>(s.points.size());
                    if (idx < 0)
                        fail_at(name, line_no, "relative vertex index " + std::string(vi) + " is before the first vertex");
                } else {
                    idx -= 1;
                }
                face.push_back(idx);
            }
            for (std::size_t k = 1; k + 1 < face.size(); ++k) {
                corners.push_back(face[0]);
                corners.push_back(face[k]);
                corners.push_back(face[k + 1]);
                corner_line.push_back(line_no);
            }
        }
        // Everything else (vt, vn, g, o, s, usemtl, mtllib, l, p...) does not describe the surface.
    }
    const auto n = static_cast<std::int64_t>(s.points.size());
    if (n > std::numeric_limits<int>::max())
        fail(name, "too many vertices");
    s.triangles.reserve(corners.size() / 3);
    for (std::size_t t = 0; t < corner_line.size(); ++t) {
        Tri tri{};
        for (std::size_t k = 0; k < 3; ++k) {
            const std::int64_t v = corners[3 * t + k];
            if (v >= n)
                fail_at(name, corner_line[t], "vertex index " + std::to_string(v + 1) + " is out of range, the file has " +
                                                  std::to_string(n) + " vertices");
            tri[k] = static_cast<int>(v);
        }
        s.triangles.push_back(tri);
    }
    return s;
}

} // namespace hexmap::io::detail
