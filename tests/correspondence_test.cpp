// Correspondence measure, non-rigid surface registration and the carried node placement.
#include <cmath>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/meshing/carried_mesh.h"
#include "hexmap/algorithms/quality/correspondence.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/pipeline.h"
#include "hexmap/algorithms/registration/surface_registration.h"
#include "hexmap/core/errors.h"

namespace hexmap {
namespace {

/// A surface with the same triangles, each vertex moved by `f`: its correspondence is known.
template <class F> TriangleSurface deformed(const TriangleSurface& s, F f)
{
    TriangleSurface out = s;
    for (Vec3& p : out.points)
        p = f(p);
    return out;
}

/// A smooth deformation of the ellipsoid fixture: one end swells, the middle bends, and points
/// slide along the long axis (a tangential part that closest points cannot see).
Vec3 swell_and_slide(const Vec3& p, double amount)
{
    const double t = p.x() / 6.0; // -1 .. 1 along the long axis
    return {p.x() + amount * 0.8 * std::sin(1.5 * t), p.y() * (1 + amount * 0.25 * (t + 1)) + amount * 0.5 * t * t,
            p.z() * (1 + amount * 0.25 * (t + 1))};
}

/// The ellipsoid fixture made asymmetric (an egg, bent, with a bump), so that registration has
/// one answer: an ellipsoid's symmetries would let it match flipped.
TriangleSurface egg()
{
    return deformed(test::make_ellipsoid(6, 5, 4), [](const Vec3& p) {
        const double t = p.x() / 6.0;
        const double bump = 0.8 * std::exp(-((p - Vec3(3, 0, 4)).squaredNorm()) / 4.0);
        return Vec3(p.x(), p.y() * (1 + 0.2 * t) + 0.6 * t * t, p.z() * (1 + 0.2 * t) + bump);
    });
}

HexMesh mesh_on(const TriangleSurface& s)
{
    const SurfaceIndex index(s);
    return mesh_blocks(test::blocks_on_ellipsoid(index), &index).mesh;
}

TEST(CorrespondenceTest, BoundaryNodesOfABoxGrid)
{
    const BlockStructure b = test::make_box_blocks(1, 1, 1, Vec3(0, 0, 0), Vec3(1, 1, 1));
    const HexMesh m = mesh_blocks(b, nullptr, [] {
                          MeshingOptions o;
                          o.projection = Projection::none;
                          return o;
                      }()).mesh; // 3x3x3 nodes
    EXPECT_EQ(boundary_nodes(m).size(), 26u);
}

// Table-driven: what mesh B does with the right places on surface B, and the error expected.
TEST(CorrespondenceTest, KnownCases)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    const HexMesh ma = mesh_on(a);
    const Vec3 shift(1.5, -0.5, 0.25);
    struct Case {
        const char* name;
        TriangleSurface b;
        HexMesh mb;
        double mean, max;
    };
    HexMesh moved = ma;
    for (Vec3& p : moved.points)
        p += shift;
    std::vector<Case> cases;
    cases.push_back({"same_mesh_same_surface", a, ma, 0.0, 0.0});
    cases.push_back({"both_translated", deformed(a, [&](const Vec3& p) { return Vec3(p + shift); }), moved, 0.0, 0.0});
    cases.push_back(
        {"surface_translated_mesh_left", deformed(a, [&](const Vec3& p) { return Vec3(p + shift); }), ma,
         shift.norm(), shift.norm()});
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        const CorrespondenceResult r = measure_correspondence(ma, a, c.mb, c.b);
        EXPECT_EQ(r.nodes.size(), boundary_nodes(ma).size());
        EXPECT_EQ(r.stats.samples, static_cast<int>(r.nodes.size()));
        EXPECT_NEAR(r.stats.mean, c.mean, 1e-9);
        EXPECT_NEAR(r.stats.max, c.max, 1e-9);
        EXPECT_LT(r.max_locate_distance, 1e-9); // mesh A's boundary lies on surface A
        EXPECT_EQ(r.error.size(), ma.points.size());
        EXPECT_DOUBLE_EQ(r.error[static_cast<size_t>(r.nodes[0])], r.offset[static_cast<size_t>(r.nodes[0])].norm());
    }
}

TEST(CorrespondenceTest, RefusesWhatCannotBeCompared)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    const HexMesh ma = mesh_on(a);
    HexMesh other = ma;
    std::swap(other.elements[0], other.elements[1]);
    EXPECT_THROW(measure_correspondence(ma, a, other, a), InvalidInput); // other connectivity
    const TriangleSurface finer = test::make_ellipsoid(6, 5, 4, 30, 60);
    EXPECT_THROW(measure_correspondence(ma, a, ma, finer), InvalidInput); // other triangles
    EXPECT_THROW(measure_correspondence(HexMesh{}, a, HexMesh{}, a), InvalidInput);
}

// The baseline recovers a rigid motion of the surface exactly.
TEST(CorrespondenceTest, BaselineFollowsARigidMotion)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    const HexMesh ma = mesh_on(a);
    const Mat3 rot = Eigen::AngleAxisd(0.3, Vec3(0.2, 1, 0.1).normalized()).toRotationMatrix();
    const TriangleSurface b = deformed(a, [&](const Vec3& p) { return Vec3(rot * p + Vec3(2, 1, -1)); });
    RegistrationOptions ro;
    ro.mode = RegistrationMode::rigid;
    const CorrespondenceResult r = measure_correspondence(ma, a, closest_point_baseline(ma, a, b, ro), b);
    EXPECT_LT(r.stats.max, 0.02);
}

TEST(SurfaceRegistrationTest, EvenSamplesDoNotDependOnTheTriangulation)
{
    std::vector<Vec3> p1, n1, p2, n2;
    sample_surface_evenly(test::make_ellipsoid(6, 5, 4, 12, 24), 0.5, p1, n1);
    sample_surface_evenly(test::make_ellipsoid(6, 5, 4, 48, 96), 0.5, p2, n2);
    ASSERT_EQ(p1.size(), n1.size());
    // The coarse ellipsoid has 266 vertices, the fine one 4514; their samples differ by a few percent.
    EXPECT_NEAR(static_cast<double>(p1.size()) / static_cast<double>(p2.size()), 1.0, 0.1);
    for (size_t i = 0; i < n1.size(); ++i)
        EXPECT_NEAR(n1[i].norm(), 1.0, 1e-12);
}

TEST(SurfaceRegistrationTest, DeformsTheTemplateOntoTheTarget)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    const TriangleSurface b = deformed(a, [](const Vec3& p) { return swell_and_slide(p, 1.0); });
    const SurfaceIndex ib(b);
    const SurfaceRegistrationResult r = register_surface_nonrigid(a, ib);
    EXPECT_GT(r.rms_before, 0.3);
    EXPECT_LT(r.rms_after, 0.1 * r.rms_before);
    EXPECT_LT(r.backward_rms_after, 0.2 * r.rms_before);
    // On the surface the field is smooth: a step of 0.01 mm moves the image by about as much.
    const PointIndex nodes(r.field.nodes);
    for (size_t v = 0; v < a.points.size(); v += 37) {
        const Vec3 p = a.points[v], q = p + 0.01 * p.cross(Vec3(0, 0, 1)).normalized();
        EXPECT_LT((r.field.apply(q, nodes) - r.field.apply(p, nodes)).norm(), 0.03) << "vertex " << v;
    }
}

TEST(SurfaceRegistrationTest, IdentityOntoItself)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    const SurfaceRegistrationResult r = register_surface_nonrigid(a, SurfaceIndex(a));
    std::vector<Vec3> p = a.points;
    r.field.apply(p);
    double worst = 0;
    for (size_t i = 0; i < p.size(); ++i)
        worst = std::max(worst, (p[i] - a.points[i]).norm());
    EXPECT_LT(worst, 1e-3);
}

TEST(SurfaceRegistrationTest, RefusesBadOptions)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    const SurfaceIndex ia(a);
    auto with = [&](auto change) {
        SurfaceRegistrationOptions o;
        change(o);
        return o;
    };
    EXPECT_THROW(register_surface_nonrigid(a, ia, with([](auto& o) { o.graph_nodes = 2; })), InvalidInput);
    EXPECT_THROW(register_surface_nonrigid(a, ia, with([](auto& o) { o.stiffness.clear(); })), InvalidInput);
    EXPECT_THROW(register_surface_nonrigid(a, ia, with([](auto& o) { o.stiffness = {1.0, -1.0}; })), InvalidInput);
    EXPECT_THROW(register_surface_nonrigid(a, ia, with([](auto& o) { o.node_neighbours = 9; })), InvalidInput);
    EXPECT_THROW(register_surface_nonrigid(a, ia, with([](auto& o) { o.backward = -1; })), InvalidInput);
}

/// The pipeline on the ellipsoid fixture onto a deformed copy, with the given placement.
PipelineResult run_on(const TriangleSurface& target, NodePlacement placement)
{
    const TriangleSurface a = egg();
    const SurfaceIndex ia(a);
    PipelineOptions o;
    o.placement = placement;
    o.improve.restarts = 0;
    return run_pipeline(test::blocks_on_ellipsoid(ia), &a, target, o);
}

// Subjects deformed from one surface by known smooth fields (so node i has a right place on
// each): the carried placement puts node i nearer that place than meshing the mapped blocks,
// with the same ids and valid elements. (Both pairs: two subjects, and the template's own bone
// and a subject. On them the affine ICP + closest point baseline does about as well as the
// carried placement: 0.050 and 0.078 mm mean against 0.057 and 0.078.)
TEST(CarriedPlacementTest, CarriesAnatomyBetterThanMeshingTheMappedBlocks)
{
    const TriangleSurface a = egg();
    struct Pair {
        const char* name;
        TriangleSurface s1, s2;
    };
    const std::vector<Pair> pairs{
        {"two_subjects", deformed(a, [](const Vec3& p) { return swell_and_slide(p, 0.1); }),
         deformed(a, [](const Vec3& p) { return swell_and_slide(p, 0.3); })},
        {"template_bone_and_a_subject", a, deformed(a, [](const Vec3& p) { return swell_and_slide(p, 0.3); })}};
    for (const Pair& pr : pairs) {
        SCOPED_TRACE(pr.name);
        DistanceStats err[2];
        std::vector<Hex> elements[2];
        for (const NodePlacement placement : {NodePlacement::carried, NodePlacement::blocks}) {
            const PipelineResult r1 = run_on(pr.s1, placement), r2 = run_on(pr.s2, placement);
            ASSERT_EQ(r1.failed_stage, PipelineStage::none) << r1.failure;
            ASSERT_EQ(r2.failed_stage, PipelineStage::none) << r2.failure;
            EXPECT_EQ(r1.placement, placement);
            EXPECT_EQ(r1.mesh.mesh.elements, r2.mesh.mesh.elements);
            EXPECT_GE(r2.quality_improved.min_scaled_jacobian, 0.3);
            const int k = placement == NodePlacement::carried ? 0 : 1;
            err[k] = measure_correspondence(r1.mesh.mesh, pr.s1, r2.mesh.mesh, pr.s2).stats;
            elements[k] = r1.mesh.mesh.elements;
            if (placement == NodePlacement::carried) {
                EXPECT_LT(r2.carried_residual.max, 0.1); // projection only removes a small residual
            }
        }
        EXPECT_EQ(elements[0], elements[1]); // the placement does not change the numbering
        EXPECT_LT(err[0].mean, err[1].mean);
        EXPECT_LT(err[0].max, err[1].max);
    }
}

// (A real case, a torus's template onto a ball, is CliTest.SlowRunFailingOnInvertedBlocksListsThem.)
TEST(PipelineTest, ATemplateThatDoesNotFitStopsAtOnce)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    const SurfaceIndex ia(a);
    PipelineOptions o;
    o.max_morph_residual_fraction = 1e-6; // no morph comes this near: every template "does not fit"
    const TriangleSurface other = deformed(a, [](const Vec3& p) { return swell_and_slide(p, 1.0); });
    const PipelineResult r = run_pipeline(test::blocks_on_ellipsoid(ia), &a, other, o);
    EXPECT_EQ(r.failed_stage, PipelineStage::registration);
    EXPECT_NE(r.failure.find("does not fit"), std::string::npos) << r.failure;
    EXPECT_TRUE(r.mesh.mesh.elements.empty());
}

} // namespace
} // namespace hexmap
