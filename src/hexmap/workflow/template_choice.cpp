#include "hexmap/workflow/template_choice.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <string>

#include "hexmap/algorithms/pipeline.h"
#include "hexmap/core/errors.h"

namespace hexmap::workflow {

namespace {

/// A fixed pseudo-random sequence (splitmix64), the same on every platform.
class Sequence {
public:
    explicit Sequence(std::uint64_t seed) : state_(seed) {}
    /// Uniform in [0, 1).
    double uniform()
    {
        state_ += 0x9E3779B97F4A7C15ULL;
        std::uint64_t z = state_;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        z ^= z >> 31;
        return static_cast<double>(z >> 11) * 0x1.0p-53;
    }
    /// Standard normal (Box-Muller).
    double normal()
    {
        const double u = 1.0 - uniform(); // (0, 1]
        const double v = uniform();
        return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
    }

private:
    std::uint64_t state_;
};

/// Thrown from a trial run's progress callback when the run takes too long.
struct TooLong {};

void check(const TemplateTrialOptions& o)
{
    if (!(o.max_run_seconds >= 0))
        throw InvalidInput("template trials: max_run_seconds must be >= 0, got " + std::to_string(o.max_run_seconds));
    if (o.trials < 0 || o.bumps < 1)
        throw InvalidInput("template trials: trials must be >= 0 and bumps >= 1, got " + std::to_string(o.trials) +
                           " and " + std::to_string(o.bumps));
    if (!(o.amplitude > 0 && o.amplitude <= 0.1))
        throw InvalidInput("template trials: amplitude must be in (0, 0.1], got " + std::to_string(o.amplitude));
    if (!(o.width > 0 && o.width <= 1))
        throw InvalidInput("template trials: width must be in (0, 1], got " + std::to_string(o.width));
    for (double f : o.factors)
        if (!(f > 0) || !std::isfinite(f))
            throw InvalidInput("template trials: block size factors must be > 0, got " + std::to_string(f));
}

/// The template run onto each copy as `run` does it with its defaults, and judged by `goals`.
TemplateTrial try_template(const VoxelBlocksResult& v, const TriangleSurface& bone,
                           const std::vector<TriangleSurface>& copies, const TemplateTrialOptions& options,
                           int max_blocks, int to_beat, const ProgressCallback& progress)
{
    TemplateTrial t;
    t.block_size = v.block_size;
    t.blocks = static_cast<int>(v.blocks.blocks.size());
    t.usable = v.inverted_blocks == 0 && t.blocks <= max_blocks;
    char text[400];
    if (!t.usable) {
        std::snprintf(text, sizeof text, "template trial: %.2f mm cubes give %d block(s), %d inverted; not tried",
                      v.block_size, t.blocks, v.inverted_blocks);
        report(progress, MessageKind::info, text);
        return t;
    }
    const RunOptions defaults;
    const PipelineOptions po = pipeline_options(defaults);
    const double aim = defaults.target_min_sj;
    t.worst = aim;
    const auto start = std::chrono::steady_clock::now();
    for (size_t k = 0; k < copies.size(); ++k) {
        if (t.passed + static_cast<int>(copies.size() - k) < to_beat) {
            // Even passing every run left, it would pass fewer than the best so far.
            t.cut = true;
            std::snprintf(text, sizeof text,
                          "template trial: %.2f mm cubes cannot pass as many runs as the best so far (%d); the "
                          "other %zu not run",
                          v.block_size, to_beat, copies.size() - k);
            report(progress, MessageKind::info, text);
            break;
        }
        ++t.runs;
        double min_sj = -1;
        std::string what;
        const auto run_start = std::chrono::steady_clock::now();
        // The chain reports progress often (every tenth sweep of the optimiser, each round and
        // stage): a run that has taken too long is stopped at its next report.
        const ProgressCallback watch = [&](MessageKind, const std::string&) {
            if (options.max_run_seconds > 0 &&
                std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count() >
                    options.max_run_seconds)
                throw TooLong{};
        };
        try {
            const PipelineResult r = run_pipeline(v.blocks, &bone, copies[k], po, watch);
            if (r.failed_stage == PipelineStage::none || r.failed_stage == PipelineStage::improvement) {
                min_sj = r.quality_improved.min_scaled_jacobian;
                const std::vector<std::string> missed = judge(r, options.goals);
                if (missed.empty() && r.failed_stage == PipelineStage::none) {
                    ++t.passed;
                    what = "pass";
                } else {
                    what = missed.empty() ? "elements left inverted" : missed.front();
                }
            } else {
                ++t.stopped;
                what = "the chain stopped";
            }
        } catch (const InvalidInput& e) {
            ++t.stopped; // a chain that refuses the copy (a misfit it stops at)
            what = std::string("refused: ") + e.what();
        } catch (const TooLong&) {
            ++t.stopped;
            min_sj = -1;
            char longer[80];
            std::snprintf(longer, sizeof longer, "stopped after %.0f s", options.max_run_seconds);
            what = longer;
        }
        t.score += std::clamp(min_sj, 0.0, aim);
        t.worst = std::min(t.worst, min_sj);
        std::snprintf(text, sizeof text, "template trial: %.2f mm cubes onto trial %zu of %zu: min scaled "
                      "Jacobian %.3f, %.160s",
                      v.block_size, k + 1, copies.size(), min_sj, what.c_str());
        report(progress, MessageKind::info, text);
    }
    t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return t;
}

/// `a` does better than `than`: more runs passed, or as many and a higher score.
bool better(const TemplateTrial& a, const TemplateTrial& than)
{
    if (a.usable != than.usable)
        return a.usable;
    if (a.passed != than.passed)
        return a.passed > than.passed;
    return a.score > than.score + 1e-9;
}

/// Every run passed, at the improvement's aim: no other size can do better.
bool perfect(const TemplateTrial& t, int trials)
{
    return t.usable && t.passed == trials && t.worst >= RunOptions{}.target_min_sj - 2e-3;
}

} // namespace

TriangleSurface deformed_copy(const TriangleSurface& surface, unsigned seed, const TemplateTrialOptions& options)
{
    check(options);
    if (surface.points.empty())
        throw InvalidInput("template trials: the surface has no points");
    const double diagonal = bounding_box(surface).diagonal();
    Sequence seq(0x5EEDULL * (static_cast<std::uint64_t>(seed) + 1));
    const double sigma = options.width * diagonal;
    std::vector<Vec3> centre(static_cast<size_t>(options.bumps)), shift(static_cast<size_t>(options.bumps));
    const size_t n = surface.points.size();
    for (int b = 0; b < options.bumps; ++b) {
        centre[b] = surface.points[std::min(n - 1, static_cast<size_t>(seq.uniform() * static_cast<double>(n)))];
        Vec3 d(seq.normal(), seq.normal(), seq.normal());
        if (d.norm() < 1e-12)
            d = Vec3::UnitX();
        shift[b] = options.amplitude * diagonal * d.normalized();
    }
    TriangleSurface out = surface;
    for (size_t i = 0; i < n; ++i) {
        Vec3 d = Vec3::Zero();
        for (int b = 0; b < options.bumps; ++b)
            d += std::exp(-(surface.points[i] - centre[b]).squaredNorm() / (2 * sigma * sigma)) * shift[b];
        out.points[i] = surface.points[i] + d;
    }
    return out;
}

TemplateChoice choose_voxel_template(const TriangleSurface& bone, const VoxelOptions& voxel,
                                     const TemplateTrialOptions& options, const ProgressCallback& progress)
{
    check(options);
    TemplateChoice c;
    c.chosen = make_voxel_blocks(bone, voxel, progress);
    if ((options.trials == 0 && options.targets.empty()) || voxel.block_size > 0)
        return c;
    std::vector<TriangleSurface> copies;
    for (int k = 0; k < options.trials; ++k)
        copies.push_back(deformed_copy(bone, static_cast<unsigned>(k + 1), options));
    copies.insert(copies.end(), options.targets.begin(), options.targets.end());
    const int runs = static_cast<int>(copies.size());
    c.tried.push_back(try_template(c.chosen, bone, copies, options, voxel.max_blocks, 0, progress));
    if (perfect(c.tried[0], runs))
        return c;
    const double first = c.chosen.block_size;
    for (double f : options.factors) {
        VoxelOptions vo = voxel;
        vo.block_size = f * first;
        char text[160];
        std::snprintf(text, sizeof text, "template trial: %.2f mm cubes (%.2f times the first)", vo.block_size, f);
        report(progress, MessageKind::info, text);
        VoxelBlocksResult v;
        try {
            v = make_voxel_blocks(bone, vo, {});
        } catch (const InvalidInput& e) {
            std::snprintf(text, sizeof text, "template trial: %.2f mm cubes: no template (%.80s)", vo.block_size, e.what());
            report(progress, MessageKind::info, text);
            continue; // e.g. no cube of this size lies inside
        }
        const int to_beat = c.tried[static_cast<size_t>(c.chosen_index)].passed;
        c.tried.push_back(try_template(v, bone, copies, options, voxel.max_blocks, to_beat, progress));
        const TemplateTrial& t = c.tried.back();
        if (better(t, c.tried[static_cast<size_t>(c.chosen_index)])) {
            c.chosen = std::move(v);
            c.chosen_index = static_cast<int>(c.tried.size()) - 1;
        }
        if (perfect(c.tried[static_cast<size_t>(c.chosen_index)], runs))
            break;
    }
    return c;
}

} // namespace hexmap::workflow
