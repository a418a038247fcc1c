#include "hexmap/algorithms/study/frame.h"

#include <cmath>
#include <string>

#include <Eigen/SVD>

#include "hexmap/core/errors.h"

namespace hexmap {

SubjectFrame fit_subject_frame(const std::vector<Vec3>& reference, const std::vector<Vec3>& subject)
{
    if (reference.size() != subject.size())
        throw InvalidInput("subject frame: the reference has " + std::to_string(reference.size()) +
                           " nodes, the subject " + std::to_string(subject.size()) + " (not the same numbering)");
    if (reference.size() < 3)
        throw InvalidInput("subject frame: at least 3 nodes are needed");
    Vec3 cr = Vec3::Zero(), cs = Vec3::Zero();
    for (std::size_t i = 0; i < reference.size(); ++i) {
        if (!reference[i].allFinite() || !subject[i].allFinite())
            throw InvalidInput("subject frame: node " + std::to_string(i + 1) + " has a coordinate that is not finite");
        cr += reference[i];
        cs += subject[i];
    }
    const double n = static_cast<double>(reference.size());
    cr /= n;
    cs /= n;
    Mat3 h = Mat3::Zero();
    double ssr = 0, sss = 0;
    for (std::size_t i = 0; i < reference.size(); ++i) {
        const Vec3 a = reference[i] - cr, b = subject[i] - cs;
        h += a * b.transpose();
        ssr += a.squaredNorm();
        sss += b.squaredNorm();
    }
    const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d sv = svd.singularValues();
    // A rotation (or reflection) is fixed only if the points span at least a plane.
    if (!(sv(1) > 1e-12 * sv(0)) || !(ssr > 0) || !(sss > 0))
        throw InvalidInput("subject frame: the nodes lie on a line; no frame can be fitted");
    SubjectFrame f;
    // Orthogonal Procrustes without the determinant fix: a mirror image keeps its reflection.
    f.rotation = svd.matrixV() * svd.matrixU().transpose();
    f.mirrored = f.rotation.determinant() < 0;
    f.scale = std::sqrt(sss / ssr);
    f.translation = cs - f.scale * (f.rotation * cr);
    double sq = 0;
    for (std::size_t i = 0; i < reference.size(); ++i)
        sq += (f.point(reference[i]) - subject[i]).squaredNorm();
    f.rms_residual = std::sqrt(sq / n);
    return f;
}

} // namespace hexmap
