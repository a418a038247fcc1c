#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "hexmap/io/io_detail.h"

namespace hexmap::io::detail {
namespace {

/// Welds exactly equal points into one index (STL repeats every corner per triangle).
class Welder {
public:
    explicit Welder(TriangleSurface& s) : s_(s) {}

    int add(double x, double y, double z)
    {
        // -0.0 == 0.0, so give both the same hash.
        const Key k{x == 0 ? 0.0 : x, y == 0 ? 0.0 : y, z == 0 ? 0.0 : z};
        const auto [it, inserted] = index_.try_emplace(k, static_cast<int>(s_.points.size()));
        if (inserted)
            s_.points.emplace_back(k[0], k[1], k[2]);
        return it->second;
    }

private:
    using Key = std::array<double, 3>;
    struct Hash {
        std::size_t operator()(const Key& k) const noexcept
        {
            std::size_t h = 1469598103934665603ull;
            for (double d : k) {
                std::uint64_t u = 0;
                std::memcpy(&u, &d, sizeof u);
                h ^= static_cast<std::size_t>(u ^ (u >> 29));
                h *= 1099511628211ull;
            }
            return h;
        }
    };
    TriangleSurface& s_;
    std::unordered_map<Key, int, Hash> index_;
};

TriangleSurface parse_binary_stl(std::string_view bytes, const std::string& name, std::uint32_t n)
{
    TriangleSurface s;
    s.triangles.reserve(n);
    Welder weld(s);
    for (std::uint32_t f = 0; f < n; ++f) {
        const char* p = bytes.data() + 84 + 50 * static_cast<std::size_t>(f) + 12;
        Tri t{};
        for (int c = 0; c < 3; ++c) {
            const double x = load<float>(p + 12 * c, false);
            const double y = load<float>(p + 12 * c + 4, false);
            const double z = load<float>(p + 12 * c + 8, false);
            if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
                fail(name, "triangle " + std::to_string(f) + " has a non-finite coordinate");
            t[static_cast<std::size_t>(c)] = weld.add(x, y, z);
        }
        s.triangles.push_back(t);
    }
    return s;
}

TriangleSurface parse_ascii_stl(std::string_view bytes, const std::string& name)
{
    Cursor c(bytes, name);
    TriangleSurface s;
    Welder weld(s);
    std::vector<int> loop;
    bool any_solid = false;
    for (;;) {
        const std::string_view start = c.token();
        if (start.empty()) {
            if (!any_solid)
                c.fail("empty ASCII STL");
            break;
        }
        if (lower(start) != "solid")
            c.fail("'solid' expected, found " + shown(start));
        any_solid = true;
        c.skip_line(); // the solid's name
        for (;;) {
            const std::string kw = lower(c.expect_token("'facet' or 'endsolid'"));
            if (kw == "endsolid") {
                c.skip_line();
                break;
            }
            if (kw != "facet")
                c.fail("'facet' or 'endsolid' expected, found " + shown(kw));
            c.skip_line(); // "normal nx ny nz": recomputed from the corners wherever needed
            if (lower(c.expect_token("'outer'")) != "outer" || lower(c.expect_token("'loop'")) != "loop")
                c.fail("'outer loop' expected");
            loop.clear();
            for (;;) {
                const std::string v = lower(c.expect_token("'vertex' or 'endloop'"));
                if (v == "endloop")
                    break;
                if (v != "vertex")
                    c.fail("'vertex' or 'endloop' expected, found " + shown(v));
                const double x = c.number("x coordinate");
                const double y = c.number("y coordinate");
                const double z = c.number("z coordinate");
                if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
                    c.fail("vertex with a non-finite coordinate");
                loop.push_back(weld.add(x, y, z));
            }
            if (loop.size() < 3)
                c.fail("facet with " + std::to_string(loop.size()) + " vertices");
            for (std::size_t k = 1; k + 1 < loop.size(); ++k)
                s.triangles.push_back({loop[0], loop[k], loop[k + 1]});
            if (lower(c.expect_token("'endfacet'")) != "endfacet")
                c.fail("'endfacet' expected");
        }
    }
    return s;
}

} // namespace

TriangleSurface parse_stl(std::string_view bytes, const std::string& name)
{
    if (bytes.size() >= 84) {
        const auto n = load<std::uint32_t>(bytes.data() + 80, false);
        const std::uint64_t expected = 84 + 50 * static_cast<std::uint64_t>(n);
        if (expected == bytes.size())
            return parse_binary_stl(bytes, name, n);
    }
    std::size_t b = 0;
    while (b < bytes.size() && (bytes[b] == ' ' || bytes[b] == '\t' || bytes[b] == '\r' || bytes[b] == '\n'))
        ++b;
    if (lower(bytes.substr(b, 5)) == "solid")
        return parse_ascii_stl(bytes, name);
    if (bytes.size() < 84)
        fail(name, "not an STL file: " + std::to_string(bytes.size()) +
                       " bytes, too short for binary STL and no 'solid' keyword");
    const auto n = load<std::uint32_t>(bytes.data() + 80, false);
    const std::uint64_t expected = 84 + 50 * static_cast<std::uint64_t>(n);
    if (expected > bytes.size()) {
        // A text file that is not an ASCII STL has letters where a binary STL keeps its
        // triangle count: say so rather than report a nonsense count.
        const bool text = std::all_of(bytes.begin() + 80, bytes.begin() + 84, [](char c) {
            const auto u = static_cast<unsigned char>(c);
            return (u >= 0x20 && u < 0x7f) || u == '\t' || u == '\n' || u == '\r';
        });
        if (text)
            fail(name, "not an STL file: it reads as text, but an ASCII STL starts with 'solid'");
        fail(name, "truncated binary STL: header says " + std::to_string(n) + " triangles, file holds " +
                       std::to_string((bytes.size() - 84) / 50));
    }
    // Some exporters pad binary STL files; the header's count is authoritative.
    return parse_binary_stl(bytes, name, n);
}

} // namespace hexmap::io::detail
