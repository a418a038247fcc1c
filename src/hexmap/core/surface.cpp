#include "hexmap/core/surface.h"

#include <utility>

namespace hexmap {

double signed_volume(const TriangleSurface& s)
{
    double v = 0;
    for (const Tri& t : s.triangles)
        v += s.points[t[0]].dot(s.points[t[1]].cross(s.points[t[2]]));
    return v / 6.0;
}

double area(const TriangleSurface& s)
{
    double a = 0;
    for (int f = 0; f < static_cast<int>(s.triangles.size()); ++f)
        a += 0.5 * triangle_normal(s, f).norm();
    return a;
}

std::vector<Vec3> vertex_normals(const TriangleSurface& s)
{
    std::vector<Vec3> n(s.points.size(), Vec3::Zero());
    for (int f = 0; f < static_cast<int>(s.triangles.size()); ++f) {
        const Vec3 a = triangle_normal(s, f); // twice the area in length
        for (int v : s.triangles[f])
            n[static_cast<size_t>(v)] += a;
    }
    for (Vec3& v : n) {
        const double l = v.norm();
        v = l > 0 ? Vec3(v / l) : Vec3::Zero();
    }
    return n;
}

Vec3 area_centroid(const TriangleSurface& s)
{
    Vec3 c = Vec3::Zero();
    double a = 0;
    for (int f = 0; f < static_cast<int>(s.triangles.size()); ++f) {
        const Tri& t = s.triangles[f];
        const double w = 0.5 * triangle_normal(s, f).norm();
        c += w * (s.points[t[0]] + s.points[t[1]] + s.points[t[2]]) / 3.0;
        a += w;
    }
    return a > 0 ? Vec3(c / a) : Vec3::Zero();
}

TriangleSurface transformed(const TriangleSurface& s, const AffineTransform& t)
{
    TriangleSurface out = s;
    for (Vec3& p : out.points)
        p = t.apply(p);
    if (t.linear.determinant() < 0)
        for (Tri& tri : out.triangles)
            std::swap(tri[1], tri[2]);
    return out;
}

} // namespace hexmap
