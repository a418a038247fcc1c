#include "hexmap/algorithms/morph/morph.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <tbb/parallel_for.h>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"

namespace hexmap {

namespace {

std::vector<Vec3> strided(const std::vector<Vec3>& p, size_t max_points)
{
    if (p.size() <= max_points)
        return p;
    std::vector<Vec3> out;
    out.reserve(max_points);
    for (size_t i = 0; i < max_points; ++i)
        out.push_back(p[i * p.size() / max_points]);
    return out;
}

/// Two-way RMS distance between point samples (closest points on the target surface one way,
/// nearest source samples the other).
double two_way_rms(const std::vector<Vec3>& s, const SurfaceIndex& target, const std::vector<Vec3>& t)
{
    const PointIndex si(s);
    double sum = 0;
    for (const Vec3& p : s)
        sum += std::pow(target.closest_point(p).distance, 2);
    for (const Vec3& q : t) {
        double d2 = 0;
        (void)si.nearest(q, &d2);
        sum += d2;
    }
    return std::sqrt(sum / static_cast<double>(s.size() + t.size()));
}

/// Unit normals of the target's surface at its points `t` (of a triangle they lie on).
std::vector<Vec3> normals_at(const std::vector<Vec3>& t, const SurfaceIndex& target)
{
    std::vector<Vec3> n(t.size());
    tbb::parallel_for(size_t(0), t.size(), [&](size_t i) {
        n[i] = target.triangle_unit_normal(target.closest_point(t[i]).triangle);
    });
    return n;
}

/// The pull on each sample of `s` (indexed by `si`): half towards its closest target point, half
/// the mean offset, along the target's normal, of the target points `t` (normals `tn`) whose
/// nearest point of the dense source `dense` (indexed by `di`) is nearest to that sample (when
/// there are any). The offsets are taken between the dense sets, whatever the level's sampling:
/// between sparse samples of one curved surface they would be as large as the surface's sag over
/// the spacing, and would drag the template off a target it already lies on. Only their normal
/// part says how far apart the surfaces are; the tangential part is the spacing of the points.
std::vector<Vec3> pulls(const std::vector<Vec3>& s, const std::vector<Vec3>& sn, const PointIndex& si,
                        const SurfaceIndex& target, const std::vector<Vec3>& t, const std::vector<Vec3>& tn,
                        const std::vector<Vec3>& dense, const std::vector<Vec3>& dense_n, const PointIndex& di)
{
    std::vector<Vec3> forward(s.size());
    tbb::parallel_for(size_t(0), s.size(), [&](size_t j) {
        std::optional<ClosestPoint> cp;
        if (!sn.empty())
            cp = target.closest_point_facing(s[j], sn[j]);
        forward[j] = (cp ? cp->point : target.closest_point(s[j]).point) - s[j];
    });
    std::vector<Vec3> back(s.size(), Vec3::Zero());
    std::vector<int> count(s.size(), 0);
    for (size_t l = 0; l < t.size(); ++l) {
        const auto k = static_cast<size_t>(di.nearest(t[l]));
        // With normals: the nearest template point faces the other way (across a thin wall or a
        // narrow notch), so this target point is not its to pull. (Taking instead the nearest of
        // the few that face its way gave poorer cervical meshes: 6 of 17 with a minimum scaled
        // Jacobian of 0.3 or more, against 9.)
        if (!dense_n.empty() && dense_n[k].dot(tn[l]) <= 0)
            continue;
        const Vec3& p = dense[k];
        const auto j = static_cast<size_t>(si.nearest(p));
        back[j] += (t[l] - p).dot(tn[l]) * tn[l];
        ++count[j];
    }
    for (size_t j = 0; j < s.size(); ++j)
        if (count[j] > 0)
            forward[j] = 0.5 * (forward[j] + back[j] / count[j]);
    return forward;
}

} // namespace

MorphResult morph_onto(const std::vector<Vec3>& source_points, const SurfaceIndex& target, std::vector<Vec3>& carried,
                       const std::vector<Hex>* blocks, const MorphOptions& o, const ProgressCallback& progress,
                       const std::vector<Vec3>& source_normals)
{
    if (!source_normals.empty() && source_normals.size() != source_points.size())
        throw InvalidInput("morph: source_normals needs one normal per source point, or none");
    if (o.levels < 1 || o.iterations < 1 || !(o.step > 0 && o.step <= 1) || o.max_points < 10 ||
        !(o.initial_width > 0) || !(o.final_width > 0) || !(o.sample_spacing >= 0) || (o.sample_spacing > 0 && o.point_limit < o.max_points))
        throw InvalidInput("morph: levels and iterations must be >= 1, step in (0, 1], widths > 0, max_points >= 10, "
                           "sample_spacing >= 0, with sample_spacing point_limit >= max_points");
    if (source_points.size() < 4)
        throw InvalidInput("morph: fewer than 4 source points");
    MorphResult r;
    std::vector<Vec3>& source = r.samples;
    const double diag = target.diagonal();
    int points = o.max_points;
    if (o.sample_spacing > 0) {
        const double spacing = o.sample_spacing * o.final_width * diag;
        const double fit = spacing > 0 ? area(target.surface()) / (spacing * spacing) : 0.0;
        if (std::isfinite(fit))
            points = static_cast<int>(std::clamp(fit, static_cast<double>(o.max_points), static_cast<double>(o.point_limit)));
    }
    source = strided(source_points, static_cast<size_t>(points));
    const std::vector<Vec3> source_n = strided(source_normals, static_cast<size_t>(points));
    const std::vector<Vec3> t_all = strided(target.surface().points, static_cast<size_t>(points));
    const std::vector<Vec3> t_normals = normals_at(t_all, target);
    r.rms_before = two_way_rms(source, target, t_all);
    double block_min = blocks ? min_scaled_jacobian(carried, *blocks) : 1.0;
    // Blocks may not get worse than this: the option, or half the start for blocks that start
    // poorer, or 0.1 below the start for blocks that start inverted.
    const double floor = block_min > 0 ? std::min(o.min_block_quality, 0.5 * block_min) : block_min - 0.1;

    const size_t ns = source.size();
    std::vector<double> block_q; // each carried block's scaled Jacobian
    const bool local = blocks && !blocks->empty() && o.local_step_control;
    if (local)
        for (const Hex& h : *blocks)
            block_q.push_back(hex_scaled_jacobian(hex::corners_of(carried, h)));
    std::vector<double> carried_step; // this iteration's step of each carried point
    std::vector<Vec3> trial;
    for (int level = 0; level < o.levels; ++level) {
        const double f = o.levels == 1 ? 1.0 : static_cast<double>(level) / (o.levels - 1);
        const double sigma = diag * o.initial_width * std::pow(o.final_width / o.initial_width, f);
        // Fewer samples at the coarse levels: about the same number within one kernel.
        const double keep = std::pow(o.final_width * diag / sigma, 2.0);
        const auto m = static_cast<size_t>(std::clamp(keep * points, 10.0, static_cast<double>(points)));
        report(progress, MessageKind::info, "morph: level " + std::to_string(level + 1) + "/" + std::to_string(o.levels) +
                                                ", kernel width " + std::to_string(sigma) + " mm, " +
                                                std::to_string(std::min<size_t>(m, source.size())) + " samples");
        for (int it = 0; it < o.iterations; ++it) {
            const std::vector<Vec3> s = strided(source, m);
            const std::vector<Vec3> sn = strided(source_n, m);
            const PointIndex si(s);
            const PointIndex di(source);
            const std::vector<Vec3> pull = pulls(s, sn, si, target, t_all, t_normals, source, source_n, di);
            const double radius = 3.0 * sigma, inv = 1.0 / (2 * sigma * sigma);
            auto field = [&](const Vec3& x) {
                auto near = si.within(x, radius);
                if (near.empty()) {
                    double d2 = 0;
                    near.emplace_back(static_cast<size_t>(si.nearest(x, &d2)), d2);
                }
                Vec3 sum = Vec3::Zero();
                double wsum = 0;
                for (const auto& [j, d2] : near) {
                    const double w = std::exp(-(d2 - near.front().second) * inv); // relative to the nearest
                    sum += w * pull[j];
                    wsum += w;
                }
                return Vec3(sum / wsum);
            };
            std::vector<Vec3> ds(ns), dc(carried.size());
            tbb::parallel_for(size_t(0), ns, [&](size_t i) { ds[i] = field(source[i]); });
            tbb::parallel_for(size_t(0), carried.size(), [&](size_t i) { dc[i] = field(carried[i]); });
            bool moved = false;
            if (local) {
                // Where a block would fall below the floor (and get worse than it is), its
                // vertices take half the step, again for the blocks still falling, and no step
                // after four halvings; the rest of the field goes on.
                carried_step.assign(carried.size(), o.step);
                for (int attempt = 0; attempt < 12 && !moved; ++attempt) {
                    trial = carried;
                    for (size_t i = 0; i < trial.size(); ++i)
                        trial[i] += carried_step[i] * dc[i];
                    bool falling = false;
                    for (size_t b = 0; b < blocks->size(); ++b) {
                        const Hex& h = (*blocks)[b];
                        const double q = hex_scaled_jacobian(hex::corners_of(trial, h));
                        if (q >= floor || q >= block_q[b])
                            continue;
                        falling = true;
                        for (int v : h)
                            carried_step[v] = carried_step[v] > o.step / 16 ? 0.5 * carried_step[v] : 0.0;
                    }
                    if (falling)
                        ++r.steps_halved;
                    else
                        moved = true;
                }
                if (moved) {
                    // The source samples take the step of their nearest carried point, so that
                    // the surface and the blocks move together.
                    const PointIndex ci(carried);
                    for (size_t i = 0; i < ns; ++i)
                        source[i] += carried_step[static_cast<size_t>(ci.nearest(source[i]))] * ds[i];
                    carried = trial;
                    for (size_t b = 0; b < blocks->size(); ++b)
                        block_q[b] = hex_scaled_jacobian(hex::corners_of(carried, (*blocks)[b]));
                    block_min = *std::min_element(block_q.begin(), block_q.end());
                }
            } else {
                // One step for all, halved while the worst block would fall below the floor.
                double step = o.step;
                for (int attempt = 0; attempt < 5 && !moved; ++attempt, step *= 0.5) {
                    std::vector<Vec3> c2 = carried;
                    for (size_t i = 0; i < c2.size(); ++i)
                        c2[i] += step * dc[i];
                    if (blocks) {
                        const double q = min_scaled_jacobian(c2, *blocks);
                        if (q < floor) {
                            ++r.steps_halved;
                            continue;
                        }
                        block_min = q;
                    }
                    carried = std::move(c2);
                    for (size_t i = 0; i < ns; ++i)
                        source[i] += step * ds[i];
                    moved = true;
                }
            }
            if (moved)
                ++r.iterations;
        }
    }
    r.rms_after = two_way_rms(source, target, t_all);
    r.min_block_quality = block_min;
    return r;
}

} // namespace hexmap
