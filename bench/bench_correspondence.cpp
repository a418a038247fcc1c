// How consistently the registration carries template points onto subjects whose correspondence
// is known: the OpenHands shape-model instances (mean, 5th and 95th percentile of the first
// mode), whose vertex v is the same anatomical point on every instance.
//
// A template point is carried onto each instance (affine registration of the template's surface,
// the non-rigid surface registration, then the closest point of the instance). Its place on the
// mean (barycentric on a triangle) gives where it should land on the other instance; the
// distance to where it did land is its error, mm. Printed for:
//   - the IA-FEMesh template surface (a foreign bone) as the template;
//   - the mean instance itself as the template (the registration's own ability to recover the
//     shape change, with no foreign template in between);
//   - the similarity and affine ICP of the mean onto the instance plus the closest point (the
//     baseline of `hexmap correspondence --baseline`);
//   - a synthetic pair: the mean and its copy scaled by 1.1 about its centroid (the truth a
//     similarity; the registration should then be exact: what remains is its own error);
//   - what the truth itself allows (fits that use the known correspondence, which no
//     registration has): the best similarity of the pair (least squares over matching vertices)
//     plus the closest point; the part of the truth's displacement along the surface that is
//     left after that similarity (which moving points onto the closest point never recovers);
//     and the best smooth fields (polynomials of degree 2-4 in the coordinates, least squares
//     over matching vertices), a limit for any smooth registration.
// Figures: mean / 95% / max over the template's vertices, and seconds per instance. (The blocks
// of `run` are mapped by another non-rigid step, morph_onto, and meshed; `hexmap correspondence`
// measures what `run` gives.)
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/registration/surface_registration.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/io/io.h"

namespace fs = std::filesystem;
using namespace hexmap;

namespace {

const fs::path shared = fs::path(HEXMAP_SHARED_DIR) / "data/anatomy/phalanx";
const fs::path example = fs::path(HEXMAP_SOURCE_DIR) / "examples/phalanx";

TriangleSurface load(const fs::path& p)
{
    TriangleSurface s = io::read_surface(p);
    prepare_surface(s, p.string());
    return s;
}

/// Where `points` of `templ` land on `subject`: registered (ICP, `mode`), then, with `nonrigid`,
/// by the non-rigid surface registration (register_surface_nonrigid, the field of `run
/// --placement carried`), then onto the subject's closest point.
std::vector<Vec3> carry(const TriangleSurface& templ, const std::vector<Vec3>& points, const TriangleSurface& subject,
                        RegistrationMode mode, bool nonrigid)
{
    RegistrationOptions ro;
    ro.mode = mode;
    const RegistrationResult reg = register_points(templ.points, subject.points, ro);
    const SurfaceIndex index(subject);
    std::vector<Vec3> out(points.size());
    for (size_t i = 0; i < points.size(); ++i)
        out[i] = reg.transform.apply(points[i]);
    if (nonrigid)
        register_surface_nonrigid(transformed(templ, reg.transform), index).field.apply(out);
    for (Vec3& p : out)
        p = index.closest_point(p).point;
    return out;
}

/// Errors of `on_b` against the truth: each point of `on_a` located on surface `a`, the same
/// triangle and barycentric coordinates on `b` (surfaces with the same triangles).
DistanceStats errors(const std::vector<Vec3>& on_a, const TriangleSurface& a, const std::vector<Vec3>& on_b,
                     const TriangleSurface& b)
{
    const SurfaceIndex ia(a);
    std::vector<double> e;
    for (size_t i = 0; i < on_a.size(); ++i) {
        const ClosestPoint cp = ia.closest_point(on_a[i]);
        const Tri& t = a.triangles[static_cast<size_t>(cp.triangle)];
        const Vec3 &p0 = a.points[t[0]], &p1 = a.points[t[1]], &p2 = a.points[t[2]];
        const Vec3 n = (p1 - p0).cross(p2 - p0);
        const double w1 = (cp.point - p0).cross(p2 - p0).dot(n) / n.squaredNorm();
        const double w2 = (p1 - p0).cross(cp.point - p0).dot(n) / n.squaredNorm();
        const Vec3 truth = (1 - w1 - w2) * b.points[t[0]] + w1 * b.points[t[1]] + w2 * b.points[t[2]];
        e.push_back((on_b[i] - truth).norm());
    }
    return distance_stats(std::move(e));
}

/// The best similarity (least squares over matching points, Umeyama 1991): maps `from` onto `to`.
Eigen::Matrix4d best_similarity(const std::vector<Vec3>& from, const std::vector<Vec3>& to)
{
    Vec3 ca = Vec3::Zero(), cb = Vec3::Zero();
    for (size_t i = 0; i < from.size(); ++i) {
        ca += from[i];
        cb += to[i];
    }
    ca /= static_cast<double>(from.size());
    cb /= static_cast<double>(to.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    double var = 0;
    for (size_t i = 0; i < from.size(); ++i) {
        cov += (to[i] - cb) * (from[i] - ca).transpose();
        var += (from[i] - ca).squaredNorm();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Vector3d d(1, 1, (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1);
    const Eigen::Matrix3d r = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
    const double scale = svd.singularValues().dot(d) / var;
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = scale * r;
    m.topRightCorner<3, 1>() = cb - scale * r * ca;
    return m;
}

Vec3 apply(const Eigen::Matrix4d& m, const Vec3& p)
{
    return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>();
}

/// The smooth field of the polynomials of `degree` in the coordinates (about the centroid, over
/// the largest extent) that best maps `from` onto `to` (least squares): where it puts `from`.
std::vector<Vec3> best_polynomial_field(const std::vector<Vec3>& from, const std::vector<Vec3>& to, int degree)
{
    Vec3 c = Vec3::Zero();
    for (const Vec3& p : from)
        c += p;
    c /= static_cast<double>(from.size());
    double extent = 0;
    for (const Vec3& p : from)
        extent = std::max(extent, (p - c).cwiseAbs().maxCoeff());
    std::vector<std::array<int, 3>> powers;
    for (int i = 0; i <= degree; ++i)
        for (int j = 0; i + j <= degree; ++j)
            for (int k = 0; i + j + k <= degree; ++k)
                powers.push_back({i, j, k});
    Eigen::MatrixXd a(from.size(), powers.size());
    Eigen::MatrixXd b(from.size(), 3);
    for (size_t r = 0; r < from.size(); ++r) {
        const Vec3 x = (from[r] - c) / extent;
        for (size_t t = 0; t < powers.size(); ++t)
            a(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(t)) =
                std::pow(x.x(), powers[t][0]) * std::pow(x.y(), powers[t][1]) * std::pow(x.z(), powers[t][2]);
        b.row(static_cast<Eigen::Index>(r)) = to[r].transpose();
    }
    const Eigen::MatrixXd coef = a.colPivHouseholderQr().solve(b);
    const Eigen::MatrixXd fit = a * coef;
    std::vector<Vec3> out(from.size());
    for (size_t r = 0; r < from.size(); ++r)
        out[r] = fit.row(static_cast<Eigen::Index>(r)).transpose();
    return out;
}

void row(const std::string& what, const DistanceStats& s, double seconds)
{
    std::printf("  %-58s %6.3f %6.3f %6.3f   %5.2f s\n", what.c_str(), s.mean, s.p95, s.max, seconds);
}

double since(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace

int main()
{
    const fs::path mean_file = shared / "openhands_index_mean_proximal.stl";
    if (!fs::exists(mean_file)) {
        std::printf("correspondence benchmark: %s not on this machine, skipped\n", mean_file.string().c_str());
        return 0;
    }
    const TriangleSurface mean = load(mean_file);
    const TriangleSurface iafemesh = load(example / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    std::printf("correspondence of carried template points, index proximal phalanx (mm: mean, 95%%, max)\n");

    std::vector<std::pair<std::string, TriangleSurface>> instances;
    for (const char* name : {"pc1_p05", "pc1_p95"})
        instances.emplace_back(std::string("mean -> ") + name,
                               load(shared / ("openhands_index_" + std::string(name) + "_proximal.stl")));
    TriangleSurface scaled = mean;
    Vec3 c = Vec3::Zero();
    for (const Vec3& p : mean.points)
        c += p;
    c /= static_cast<double>(mean.points.size());
    for (Vec3& p : scaled.points)
        p = c + 1.1 * (p - c);
    instances.emplace_back("mean -> mean scaled by 1.1 (truth: a similarity)", scaled);

    // The template's points on the mean, once.
    const auto fa = carry(iafemesh, iafemesh.points, mean, RegistrationMode::affine, true);
    const auto ga = carry(iafemesh, iafemesh.points, mean, RegistrationMode::affine, false);
    for (const auto& [name, inst] : instances) {
        if (inst.triangles != mean.triangles || inst.points.size() != mean.points.size()) {
            std::printf("%s: not the mean's triangles after reading, skipped\n", name.c_str());
            continue;
        }
        std::printf("%s\n", name.c_str());
        auto t0 = std::chrono::steady_clock::now();
        const auto fb = carry(iafemesh, iafemesh.points, inst, RegistrationMode::affine, true);
        row("IA-FEMesh surface, affine + non-rigid, onto each", errors(fa, mean, fb, inst), since(t0));
        t0 = std::chrono::steady_clock::now();
        const auto gb = carry(iafemesh, iafemesh.points, inst, RegistrationMode::affine, false);
        row("IA-FEMesh surface, affine only, onto each", errors(ga, mean, gb, inst), since(t0));
        t0 = std::chrono::steady_clock::now();
        const auto hb = carry(mean, mean.points, inst, RegistrationMode::affine, true);
        row("the mean as template, affine + non-rigid", errors(mean.points, mean, hb, inst), since(t0));
        for (RegistrationMode m : {RegistrationMode::similarity, RegistrationMode::affine}) {
            t0 = std::chrono::steady_clock::now();
            const auto bb = carry(mean, mean.points, inst, m, false);
            row(std::string("baseline: ") + (m == RegistrationMode::similarity ? "similarity" : "affine") +
                    " ICP of the mean + closest point",
                errors(mean.points, mean, bb, inst), since(t0));
        }
        // What the truth allows, with the correspondence known.
        const Eigen::Matrix4d sim = best_similarity(mean.points, inst.points);
        const SurfaceIndex index(inst);
        std::vector<Vec3> closest(mean.points.size());
        for (size_t i = 0; i < mean.points.size(); ++i)
            closest[i] = index.closest_point(apply(sim, mean.points[i])).point;
        row("truth: the best similarity + closest point", errors(mean.points, mean, closest, inst), 0);
        // The truth's displacement left after that similarity, split at the instance's vertex
        // normals: what lies along the surface no projection recovers.
        const std::vector<Vec3> normals = vertex_normals(inst);
        std::vector<double> along, across;
        for (size_t i = 0; i < mean.points.size(); ++i) {
            const Vec3 left = inst.points[i] - apply(sim, mean.points[i]);
            across.push_back(std::abs(left.dot(normals[i])));
            along.push_back((left - left.dot(normals[i]) * normals[i]).norm());
        }
        row("truth: what the similarity leaves, along the surface", distance_stats(std::move(along)), 0);
        row("truth: what the similarity leaves, across the surface", distance_stats(std::move(across)), 0);
        for (int degree : {2, 3, 4}) {
            const std::vector<Vec3> fit = best_polynomial_field(mean.points, inst.points, degree);
            std::vector<double> e;
            for (size_t i = 0; i < fit.size(); ++i)
                e.push_back((fit[i] - inst.points[i]).norm());
            row("truth: the best polynomial field of degree " + std::to_string(degree), distance_stats(std::move(e)), 0);
        }
    }
    return 0;
}
