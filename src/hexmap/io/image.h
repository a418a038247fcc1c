#pragma once
/// \file image.h
/// \brief Scalar volumes (CT scans) in world coordinates, and reading them through VTK's readers.
///
/// A voxel (i, j, k) has its centre at `origin + direction * diag(spacing) * (i, j, k)`, in mm.
/// The world frame is the one the file states; hexmap does not convert between conventions:
/// - NIfTI (`.nii`, `.nii.gz`): the file's sform when it has one (sform_code > 0), else its qform,
///   else the voxel spacing alone. These are RAS coordinates (+x right, +y anterior, +z superior),
///   kept as RAS. The stored values are rescaled by scl_slope / scl_inter when scl_slope != 0.
/// - MetaImage (`.mha`, `.mhd`), NRRD (`.nrrd`, `.nhdr`), VTK image data (`.vti`) and legacy VTK
///   structured points (`.vtk`): origin, spacing and (where VTK reads one) direction as VTK's
///   reader gives them (an oblique MetaImage TransformMatrix or NRRD space directions may not be
///   carried by VTK 9.1's readers: not checked here).
///   ITK and DICOM-derived files are in LPS (+x left, +y posterior).
/// - A DICOM series (a directory): stored values times RescaleSlope plus RescaleIntercept (HU for
///   CT); ImagePositionPatient and PixelSpacing in the patient (LPS) frame. Only axis-aligned
///   series (ImageOrientationPatient 1,0,0 / 0,1,0) are read; VTK's reader turns the rows upside
///   down, which the direction (0,-1,0) of j undoes.
/// A mesh must be in the same frame as its CT: a surface segmented in another convention has its
/// x and y negated (RAS <-> LPS) before meshing.

#include <array>
#include <filesystem>
#include <vector>

#include "hexmap/core/types.h"

namespace hexmap::io {

/// A 3D scalar image: #dims[0] x #dims[1] x #dims[2] voxels, i fastest.
struct ScalarImage {
    std::array<int, 3> dims{0, 0, 0};   ///< voxels along i, j, k (each >= 2)
    Vec3 spacing = Vec3::Ones();        ///< mm between voxel centres along i, j, k (> 0)
    Vec3 origin = Vec3::Zero();         ///< mm, centre of voxel (0, 0, 0)
    Mat3 direction = Mat3::Identity();  ///< columns: world directions of i, j, k (unit vectors)
    std::vector<float> values;          ///< dims[0] * dims[1] * dims[2] values, index i + dims[0] * (j + dims[1] * k)

    /// Value of voxel (i, j, k) (no bounds check).
    [[nodiscard]] float at(int i, int j, int k) const
    {
        return values[static_cast<std::size_t>(i) +
                      static_cast<std::size_t>(dims[0]) * (static_cast<std::size_t>(j) +
                                                           static_cast<std::size_t>(dims[1]) * static_cast<std::size_t>(k))];
    }
    /// World position (mm) of continuous voxel index `ijk`.
    [[nodiscard]] Vec3 world_of(const Vec3& ijk) const { return origin + direction * spacing.cwiseProduct(ijk); }
    /// Continuous voxel index of world point `p` (mm).
    [[nodiscard]] Vec3 index_of(const Vec3& p) const;
    /// \brief Trilinear interpolation at world point `p` (mm). The image covers its voxels, up to
    /// half a voxel beyond the outer voxel centres; there the nearest centres' values are used.
    /// \param inside set (when not null) to whether `p` lies in that region; outside, the value of
    /// the nearest point of the region is returned.
    [[nodiscard]] double value_at(const Vec3& p, bool* inside = nullptr) const;
    /// World bounding box (mm) of the region the voxels cover (half a voxel beyond the centres).
    [[nodiscard]] BoundingBox bounds() const;
};

/// \brief Reads a scalar volume by extension (case-insensitive): `.nii`, `.nii.gz`, `.mha`,
/// `.mhd`, `.nrrd`, `.nhdr`, `.vti`, `.vtk` (structured points); a directory is read as a DICOM
/// series. Geometry and values as described in this file's header.
/// \throw IoError naming the file and the problem: missing, unreadable, unknown extension, not
/// 3D (fewer than 2 voxels along an axis), no scalars, more than one component, non-finite or
/// zero spacing, an oblique DICOM series.
ScalarImage read_image(const std::filesystem::path& path);

} // namespace hexmap::io
