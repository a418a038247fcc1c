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
//     similarity; the registration should then be exact: what remains is its own error).
// Figures: mean / 95% / max over the template's vertices, and seconds per instance. (The blocks
// of `run` are mapped by another non-rigid step, morph_onto, and meshed; `hexmap correspondence`
// measures what `run` gives.)
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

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
    }
    return 0;
}
