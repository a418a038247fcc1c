#include "hexmap/algorithms/spatial.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <nanoflann.hpp>

#include "hexmap/core/errors.h"

namespace hexmap {

// ------------------------------------------------------------------ k-d tree

namespace {

struct CloudAdaptor {
    std::vector<Vec3> pts;
    [[nodiscard]] size_t kdtree_get_point_count() const { return pts.size(); }
    [[nodiscard]] double kdtree_get_pt(size_t i, size_t d) const { return pts[i][static_cast<int>(d)]; }
    template <class Box> bool kdtree_get_bbox(Box&) const { return false; }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>,
                                                   CloudAdaptor, 3, size_t>;

} // namespace

struct PointIndex::Impl {
    CloudAdaptor cloud;
    KdTree tree;
    explicit Impl(const std::vector<Vec3>& p)
        : cloud{p}, tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10))
    {
        tree.buildIndex();
    }
};

PointIndex::PointIndex(const std::vector<Vec3>& points)
{
    if (points.empty())
        throw InvalidInput("a point index needs at least one point");
    impl_ = std::make_unique<Impl>(points);
}
PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

int PointIndex::nearest(const Vec3& q, double* squared_distance) const
{
    size_t idx = 0;
    double d2 = 0;
    nanoflann::KNNResultSet<double, size_t> rs(1);
    rs.init(&idx, &d2);
    impl_->tree.findNeighbors(rs, q.data(), nanoflann::SearchParams());
    if (squared_distance)
        *squared_distance = d2;
    return static_cast<int>(idx);
}

const std::vector<Vec3>& PointIndex::points() const { return impl_->cloud.pts; }

std::vector<std::pair<size_t, double>> PointIndex::nearest_k(const Vec3& q, size_t k) const
{
    k = std::min(k, impl_->cloud.pts.size());
    std::vector<size_t> idx(k);
    std::vector<double> d2(k);
    nanoflann::KNNResultSet<double, size_t> rs(k);
    rs.init(idx.data(), d2.data());
    impl_->tree.findNeighbors(rs, q.data(), nanoflann::SearchParams());
    std::vector<std::pair<size_t, double>> out(rs.size());
    for (size_t i = 0; i < out.size(); ++i)
        out[i] = {idx[i], d2[i]};
    return out;
}

std::vector<std::pair<size_t, double>> PointIndex::within(const Vec3& q, double radius) const
{
    std::vector<std::pair<size_t, double>> out;
    nanoflann::SearchParams params;
    params.sorted = true;
    impl_->tree.radiusSearch(q.data(), radius * radius, out, params);
    return out;
}

// ------------------------------------------------------------------ triangle geometry

Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c)
{
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0)
        return a;
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3)
        return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        return a + v * ab;
    }
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6)
        return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double w = d2 / (d2 - d6);
        return a + w * ac;
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + w * (c - b);
    }
    const double denom = va + vb + vc;
    if (!(std::abs(denom) > 0))
        return a; // degenerate triangle: any vertex is as good
    const double v = vb / denom, w = vc / denom;
    return a + ab * v + ac * w;
}

namespace {

// Line-triangle intersection (Moller-Trumbore); t of any sign.
bool line_triangle(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c, double& t)
{
    const Vec3 e1 = b - a, e2 = c - a;
    const Vec3 pv = d.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-300)
        return false;
    const double inv = 1.0 / det;
    const Vec3 tv = o - a;
    const double u = tv.dot(pv) * inv;
    if (u < 0 || u > 1)
        return false;
    const Vec3 qv = tv.cross(e1);
    const double v = d.dot(qv) * inv;
    if (v < 0 || u + v > 1)
        return false;
    t = e2.dot(qv) * inv;
    return true;
}

double box_squared_distance(const BoundingBox& b, const Vec3& p)
{
    const Vec3 d = (b.min - p).cwiseMax(p - b.max).cwiseMax(0.0);
    return d.squaredNorm();
}

// Smallest |t| of the line o + t d inside the box, limited to |t| <= max_t; infinity if none.
double box_line_min_abs_t(const BoundingBox& b, const Vec3& o, const Vec3& d, double max_t)
{
    double lo = -max_t, hi = max_t;
    for (int k = 0; k < 3; ++k) {
        if (std::abs(d[k]) < 1e-300) {
            if (o[k] < b.min[k] || o[k] > b.max[k])
                return std::numeric_limits<double>::infinity();
            continue;
        }
        double t0 = (b.min[k] - o[k]) / d[k], t1 = (b.max[k] - o[k]) / d[k];
        if (t0 > t1)
            std::swap(t0, t1);
        lo = std::max(lo, t0);
        hi = std::min(hi, t1);
        if (lo > hi)
            return std::numeric_limits<double>::infinity();
    }
    if (lo <= 0 && hi >= 0)
        return 0;
    return std::min(std::abs(lo), std::abs(hi));
}

double solid_angle(const Vec3& a, const Vec3& b, const Vec3& c)
{
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    return 2.0 * std::atan2(num, den);
}

struct Node {
    BoundingBox box;
    int left = -1, right = -1; // children; -1 for a leaf
    int begin = 0, end = 0;    // range in the triangle order (leaves)
    Vec3 center = Vec3::Zero(); // area-weighted centroid of the triangles below
    Vec3 area_vector = Vec3::Zero(); // sum of area * unit normal below, mm^2
    double radius = 0;          // of a ball around `center` holding every triangle below
};

constexpr int leaf_size = 8;
// Distance, in cluster radii, beyond which a cluster of triangles is replaced by its dipole in
// the winding number (Barill et al. 2018 use 2 with second-order terms; with the first-order
// dipole alone 3 keeps the error below about 1e-3 on smooth closed surfaces).
constexpr double winding_beta = 3.0;

} // namespace

struct SurfaceIndex::Impl {
    TriangleSurface surface;
    std::vector<int> order; // triangle ids, grouped by leaf
    std::vector<Node> nodes;
    double diagonal = 0;

    int build(int begin, int end, const std::vector<Vec3>& centroids)
    {
        const int id = static_cast<int>(nodes.size());
        nodes.emplace_back();
        Node n;
        n.begin = begin;
        n.end = end;
        BoundingBox cbox;
        double total_area = 0;
        Vec3 weighted = Vec3::Zero();
        for (int i = begin; i < end; ++i) {
            const int f = order[i];
            const Tri& t = surface.triangles[f];
            for (int k = 0; k < 3; ++k)
                n.box.extend(surface.points[t[k]]);
            cbox.extend(centroids[f]);
            const Vec3 nrm = triangle_normal(surface, f);
            n.area_vector += 0.5 * nrm;
            const double a = 0.5 * nrm.norm();
            total_area += a;
            weighted += a * centroids[f];
        }
        n.center = total_area > 0 ? Vec3(weighted / total_area) : n.box.center();
        for (int k = 0; k < 8; ++k) {
            const Vec3 corner((k & 1) ? n.box.max.x() : n.box.min.x(), (k & 2) ? n.box.max.y() : n.box.min.y(),
                              (k & 4) ? n.box.max.z() : n.box.min.z());
            n.radius = std::max(n.radius, (corner - n.center).norm());
        }
        if (end - begin > leaf_size) {
            int axis = 0;
            (cbox.max - cbox.min).maxCoeff(&axis);
            const int mid = (begin + end) / 2;
            std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                             [&](int x, int y) { return centroids[x][axis] < centroids[y][axis]; });
            const int l = build(begin, mid, centroids);
            const int r = build(mid, end, centroids);
            n.left = l;
            n.right = r;
        }
        nodes[id] = n;
        return id;
    }

    double winding(int node, const Vec3& q) const
    {
        const Node& n = nodes[node];
        const Vec3 r = n.center - q;
        const double dist = r.norm();
        if (dist > winding_beta * n.radius) // far enough for the cluster to act as its dipole
            return r.dot(n.area_vector) / (dist * dist * dist);
        if (n.left < 0) {
            double w = 0;
            for (int i = n.begin; i < n.end; ++i) {
                const Tri& t = surface.triangles[order[i]];
                w += solid_angle(surface.points[t[0]] - q, surface.points[t[1]] - q, surface.points[t[2]] - q);
            }
            return w;
        }
        return winding(n.left, q) + winding(n.right, q);
    }
};

SurfaceIndex::SurfaceIndex(const TriangleSurface& surface)
{
    if (surface.triangles.empty())
        throw InvalidInput("a surface index needs at least one triangle");
    impl_ = std::make_unique<Impl>();
    Impl& m = *impl_;
    m.surface = surface;
    const int nf = static_cast<int>(surface.triangles.size());
    std::vector<Vec3> centroids(nf);
    for (int f = 0; f < nf; ++f) {
        const Tri& t = surface.triangles[f];
        centroids[f] = (surface.points[t[0]] + surface.points[t[1]] + surface.points[t[2]]) / 3.0;
    }
    m.order.resize(nf);
    for (int f = 0; f < nf; ++f)
        m.order[f] = f;
    m.nodes.reserve(2 * (nf / leaf_size + 1) * 2);
    m.build(0, nf, centroids);
    m.diagonal = bounding_box(surface).diagonal();
}

SurfaceIndex::~SurfaceIndex() = default;
SurfaceIndex::SurfaceIndex(SurfaceIndex&&) noexcept = default;
SurfaceIndex& SurfaceIndex::operator=(SurfaceIndex&&) noexcept = default;

const TriangleSurface& SurfaceIndex::surface() const { return impl_->surface; }
double SurfaceIndex::diagonal() const { return impl_->diagonal; }

Vec3 SurfaceIndex::triangle_unit_normal(int f) const
{
    const Vec3 n = triangle_normal(impl_->surface, f);
    const double l = n.norm();
    return l > 0 ? Vec3(n / l) : Vec3::Zero();
}

namespace {

// Depth-first search of the hierarchy, nearer child first, pruned by the best distance so far;
// only triangles for which `admit(f)` holds count. best.triangle stays -1 when none does.
template <class Admit>
ClosestPoint search_closest(const std::vector<Node>& nodes, const std::vector<int>& order,
                            const TriangleSurface& surface, const Vec3& q, Admit&& admit)
{
    ClosestPoint best;
    double best_d2 = std::numeric_limits<double>::infinity();
    std::array<int, 128> stack{};
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& n = nodes[stack[--top]];
        if (box_squared_distance(n.box, q) >= best_d2)
            continue;
        if (n.left < 0) {
            for (int i = n.begin; i < n.end; ++i) {
                const int f = order[i];
                if (!admit(f))
                    continue;
                const Tri& t = surface.triangles[f];
                const Vec3 c = closest_point_on_triangle(q, surface.points[t[0]], surface.points[t[1]],
                                                         surface.points[t[2]]);
                const double d2 = (c - q).squaredNorm();
                if (d2 < best_d2) {
                    best_d2 = d2;
                    best.point = c;
                    best.triangle = f;
                }
            }
            continue;
        }
        const double dl = box_squared_distance(nodes[n.left].box, q);
        const double dr = box_squared_distance(nodes[n.right].box, q);
        // Push the farther child first so the nearer is searched first.
        if (dl < dr) {
            stack[top++] = n.right;
            stack[top++] = n.left;
        } else {
            stack[top++] = n.left;
            stack[top++] = n.right;
        }
    }
    best.distance = best.triangle >= 0 ? std::sqrt(best_d2) : std::numeric_limits<double>::infinity();
    return best;
}

} // namespace

ClosestPoint SurfaceIndex::closest_point(const Vec3& q) const
{
    const Impl& m = *impl_;
    return search_closest(m.nodes, m.order, m.surface, q, [](int) { return true; });
}

std::optional<ClosestPoint> SurfaceIndex::closest_point_facing(const Vec3& q, const Vec3& direction,
                                                               double min_cos) const
{
    const Impl& m = *impl_;
    const double l = direction.norm();
    if (!(l > 0))
        return closest_point(q);
    const Vec3 d = direction / l;
    auto faces = [&](int f) {
        const Vec3 n = triangle_normal(m.surface, f);
        const double nl = n.norm();
        return nl > 0 && n.dot(d) > min_cos * nl;
    };
    // Most queries lie on their own side already: then the plain search, whose pruning the
    // triangles facing away do not weaken, is the answer.
    if (const ClosestPoint plain = closest_point(q); plain.triangle >= 0 && faces(plain.triangle))
        return plain;
    const ClosestPoint cp = search_closest(m.nodes, m.order, m.surface, q, faces);
    if (cp.triangle < 0)
        return std::nullopt;
    return cp;
}

std::optional<RayHit> SurfaceIndex::nearest_line_hit(const Vec3& origin, const Vec3& direction, double max_t,
                                                    bool facing) const
{
    const Impl& m = *impl_;
    std::optional<RayHit> best;
    double best_abs = max_t;
    std::array<int, 128> stack{};
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& n = m.nodes[stack[--top]];
        if (box_line_min_abs_t(n.box, origin, direction, best_abs) > best_abs)
            continue;
        if (n.left < 0) {
            for (int i = n.begin; i < n.end; ++i) {
                const int f = m.order[i];
                const Tri& t = m.surface.triangles[f];
                if (facing && triangle_normal(m.surface, f).dot(direction) <= 0)
                    continue;
                double tt = 0;
                if (line_triangle(origin, direction, m.surface.points[t[0]], m.surface.points[t[1]],
                                  m.surface.points[t[2]], tt) &&
                    std::abs(tt) <= best_abs) {
                    best_abs = std::abs(tt);
                    best = RayHit{origin + tt * direction, f, tt};
                }
            }
            continue;
        }
        stack[top++] = n.left;
        stack[top++] = n.right;
    }
    return best;
}

double SurfaceIndex::winding_number(const Vec3& q) const
{
    return impl_->winding(0, q) / (4.0 * std::numbers::pi);
}

} // namespace hexmap
