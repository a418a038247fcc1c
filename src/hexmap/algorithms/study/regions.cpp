#include "hexmap/algorithms/study/regions.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"

namespace hexmap {

namespace {

bool valid_region_name(const std::string& s)
{
    if (s.empty() || s.size() > 64 || !std::isalpha(static_cast<unsigned char>(s[0])))
        return false;
    return std::all_of(s.begin(), s.end(),
                       [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

void check_shape(const RegionShape& s, const std::string& name)
{
    auto bad = [&](const std::string& what) { throw InvalidInput("region " + name + ": " + what); };
    switch (s.kind) {
    case RegionShape::Kind::box:
        if (!s.min.allFinite() || !s.max.allFinite() || (s.min.array() > s.max.array()).any())
            bad("the box's min must be finite and not above its max in any coordinate");
        break;
    case RegionShape::Kind::sphere:
        if (!s.center.allFinite() || !(s.radius > 0) || !std::isfinite(s.radius))
            bad("the sphere needs a finite centre and a radius > 0 mm");
        break;
    case RegionShape::Kind::half_space:
        if (!s.point.allFinite() || !s.normal.allFinite() || !(s.normal.norm() > 0))
            bad("the half-space needs a finite point and a non-zero normal");
        break;
    case RegionShape::Kind::end:
        if (!s.axis.allFinite() || !(s.axis.norm() > 0))
            bad("the end needs a non-zero axis");
        if (!(s.length > 0) || !std::isfinite(s.length))
            bad("the end needs a length > 0 mm");
        break;
    }
}

} // namespace

bool inside(const RegionShape& s, const Vec3& p, double extreme)
{
    switch (s.kind) {
    case RegionShape::Kind::box:
        return (p.array() >= s.min.array()).all() && (p.array() <= s.max.array()).all();
    case RegionShape::Kind::sphere:
        return (p - s.center).norm() <= s.radius;
    case RegionShape::Kind::half_space:
        return (p - s.point).dot(s.normal) >= 0;
    case RegionShape::Kind::end: {
        const double v = p.dot(s.axis.normalized());
        return s.at_max ? v >= extreme - s.length : v <= extreme + s.length;
    }
    }
    return false;
}

io::FeRegion select_region(const HexMesh& mesh, const std::string& name, const RegionShape& shape,
                           RegionNodes which)
{
    if (!valid_region_name(name))
        throw InvalidInput("region '" + name +
                           "': a name is a letter, then letters, digits or '_' (at most 64 characters)");
    check_shape(shape, name);
    if (mesh.elements.empty())
        throw InvalidInput("region " + name + ": the mesh has no element");
    const int n = static_cast<int>(mesh.points.size());
    for (const Hex& h : mesh.elements)
        for (int v : h)
            if (v < 0 || v >= n)
                throw InvalidInput("region " + name + ": an element refers to node " + std::to_string(v) +
                                   " of " + std::to_string(n));

    double extreme = 0;
    if (shape.kind == RegionShape::Kind::end) {
        const Vec3 a = shape.axis.normalized();
        extreme = shape.at_max ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
        for (const Vec3& p : mesh.points)
            extreme = shape.at_max ? std::max(extreme, p.dot(a)) : std::min(extreme, p.dot(a));
    }

    const auto faces = io::boundary_faces(mesh);
    std::vector<char> on_boundary(mesh.points.size(), 0);
    for (const auto& [e, f] : faces)
        for (int k : hex::faces[static_cast<std::size_t>(f)])
            on_boundary[static_cast<std::size_t>(mesh.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(k)])] = 1;

    io::FeRegion r;
    r.name = name;
    for (int i = 0; i < n; ++i)
        if ((which == RegionNodes::all || on_boundary[static_cast<std::size_t>(i)] != 0) &&
            inside(shape, mesh.points[static_cast<std::size_t>(i)], extreme))
            r.nodes.push_back(i);
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        Vec3 c = Vec3::Zero();
        for (int v : mesh.elements[e])
            c += mesh.points[static_cast<std::size_t>(v)];
        if (inside(shape, c / 8.0, extreme))
            r.elements.push_back(static_cast<int>(e));
    }
    for (const auto& [e, f] : faces) {
        Vec3 c = Vec3::Zero();
        for (int k : hex::faces[static_cast<std::size_t>(f)])
            c += mesh.points[static_cast<std::size_t>(mesh.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(k)])];
        if (inside(shape, c / 4.0, extreme))
            r.faces.emplace_back(e, f);
    }
    return r;
}

} // namespace hexmap
