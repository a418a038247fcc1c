// Choosing a voxel template by runs onto deformed copies of its bone (template_choice.h).
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/pipeline.h"
#include "hexmap/core/errors.h"
#include "hexmap/workflow/template_choice.h"

namespace {

using namespace hexmap;
using workflow::TemplateTrialOptions;

double largest_move(const TriangleSurface& a, const TriangleSurface& b)
{
    double m = 0;
    for (size_t i = 0; i < a.points.size(); ++i)
        m = std::max(m, (a.points[i] - b.points[i]).norm());
    return m;
}

TEST(TemplateChoiceTest, DeformedCopyIsTheSameForASeedAndFoldsNoTriangle)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    const TemplateTrialOptions o;
    const TriangleSurface a = workflow::deformed_copy(s, 1, o), again = workflow::deformed_copy(s, 1, o);
    const TriangleSurface b = workflow::deformed_copy(s, 2, o);
    ASSERT_EQ(a.points.size(), s.points.size());
    EXPECT_EQ(a.triangles, s.triangles);
    EXPECT_EQ(largest_move(a, again), 0.0);
    EXPECT_GT(largest_move(a, b), 0.0);
    const double diagonal = bounding_box(s).diagonal();
    // Some point moves by a good part of a bump's amplitude, and no triangle folds over: the
    // copy is a smooth deformation of the bone, not a crumpled one (bumps of 0.1 of the diagonal
    // and a width of 0.02 fold some).
    EXPECT_GT(largest_move(a, s), 0.3 * o.amplitude * diagonal);
    for (const TriangleSurface* copy : {&a, &b})
        for (const auto& t : s.triangles) {
            const Vec3 n0 = (s.points[t[1]] - s.points[t[0]]).cross(s.points[t[2]] - s.points[t[0]]);
            const Vec3 n1 = (copy->points[t[1]] - copy->points[t[0]]).cross(copy->points[t[2]] - copy->points[t[0]]);
            ASSERT_GT(n0.dot(n1), 0);
        }
}

TEST(TemplateChoiceTest, RejectsUnusableOptions)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    for (auto change : {+[](TemplateTrialOptions& o) { o.trials = -1; }, +[](TemplateTrialOptions& o) { o.bumps = 0; },
                        +[](TemplateTrialOptions& o) { o.amplitude = 0; }, +[](TemplateTrialOptions& o) { o.width = 2; },
                        +[](TemplateTrialOptions& o) { o.factors = {1.1, 0}; },
                        +[](TemplateTrialOptions& o) { o.max_run_seconds = -1; },
                        +[](TemplateTrialOptions& o) { o.max_run_seconds = std::nan(""); }}) {
        TemplateTrialOptions o;
        change(o);
        EXPECT_THROW(workflow::choose_voxel_template(s, VoxelOptions{}, o), InvalidInput);
    }
}

// An ellipsoid's template passes its runs onto the copies: it is the template make_voxel_blocks
// gives, and no other size is tried.
TEST(TemplateChoiceTest, FirstTemplateIsKeptWhenItsRunsPass)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    TemplateTrialOptions o;
    o.trials = 2;
    const workflow::TemplateChoice c = workflow::choose_voxel_template(s, VoxelOptions{}, o);
    const VoxelBlocksResult plain = make_voxel_blocks(s, VoxelOptions{});
    ASSERT_EQ(c.tried.size(), 1u);
    EXPECT_EQ(c.chosen_index, 0);
    EXPECT_EQ(c.tried[0].passed, 2);
    EXPECT_EQ(c.tried[0].stopped, 0);
    EXPECT_NEAR(c.tried[0].score, 2 * 0.5, 0.01);
    EXPECT_EQ(c.chosen.blocks.points, plain.blocks.points);
    EXPECT_EQ(c.chosen.block_size, plain.block_size);
}

// A fit goal that the first template's runs miss and finer ones meet (finer cubes have finer
// seeds, whose meshes follow the surface closer): the other sizes are run, and the finer one
// that passes is kept.
TEST(TemplateChoiceTest, AnotherSizeIsKeptWhenItsRunsDoBetter)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    TemplateTrialOptions o;
    o.trials = 1;
    // How closely the first template's mesh follows the copy.
    const VoxelBlocksResult first = make_voxel_blocks(s, VoxelOptions{});
    const workflow::RunOptions defaults;
    const PipelineResult r = run_pipeline(first.blocks, &s, workflow::deformed_copy(s, 1, o),
                                          workflow::pipeline_options(defaults));
    const double fit = r.fidelity.surface_to_mesh_by_area.mean;
    ASSERT_GT(fit, 0);
    o.goals.fit_mean = 0.9 * fit;
    o.factors = {1.25, 0.85};
    const workflow::TemplateChoice c = workflow::choose_voxel_template(s, VoxelOptions{}, o);
    ASSERT_EQ(c.tried.size(), 3u);
    EXPECT_EQ(c.tried[0].passed, 0);
    EXPECT_EQ(c.tried[1].passed, 0); // coarser: farther still
    EXPECT_EQ(c.tried[2].passed, 1);
    EXPECT_EQ(c.chosen_index, 2);
    EXPECT_NEAR(c.chosen.block_size, 0.85 * first.block_size, 1e-9);
    EXPECT_NEAR(c.tried[1].block_size, 1.25 * first.block_size, 1e-9);
}

// Runs that take longer than max_run_seconds are stopped and count as failed; when every size
// fails, the first template is kept.
TEST(TemplateChoiceTest, RunsOverTheTimeLimitAreStoppedAndTheFirstTemplateKept)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    TemplateTrialOptions o;
    o.trials = 1;
    o.factors = {1.25};
    o.max_run_seconds = 1e-6;
    const workflow::TemplateChoice c = workflow::choose_voxel_template(s, VoxelOptions{}, o);
    ASSERT_EQ(c.tried.size(), 2u);
    for (const workflow::TemplateTrial& t : c.tried) {
        EXPECT_TRUE(t.usable);
        EXPECT_EQ(t.stopped, 1);
        EXPECT_EQ(t.passed, 0);
        EXPECT_EQ(t.score, 0);
    }
    EXPECT_EQ(c.chosen_index, 0);
    EXPECT_EQ(c.chosen.block_size, make_voxel_blocks(s, VoxelOptions{}).block_size);
}

} // namespace
