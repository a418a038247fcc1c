#pragma once
/// \file bone_material.h
/// \brief Bone material properties from a CT scan, integrated over each hex element, and grouped
/// into a few materials for an FE model: the method of Bonemat (Taddei et al., "The material
/// mapping strategy influences the accuracy of CT-based finite element models of bones",
/// Med Eng Phys 29, 2007).
///
/// At each integration point x of an element the CT gives HU(x) (trilinear interpolation); the
/// calibration gives the apparent density rho = a + b HU (g/cm^3), and the density-modulus
/// relation E = c rho^d (MPa; rho below 0 taken as 0). With `integrate = youngs_modulus` the
/// element's modulus is the mean of E(rho(HU(x))) over its volume (Bonemat's "E integration");
/// with `integrate = hounsfield` the mean HU is converted instead. Means are Gauss-Legendre
/// quadratures of the trilinear (isoparametric) map of each hex, weighted by |det J|.

#include <string>
#include <vector>

#include "hexmap/core/blocks.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/image.h"

namespace hexmap {

/// What is averaged over an element.
enum class MaterialIntegration {
    youngs_modulus, ///< E(rho(HU(x))) integrated, then the minimum applied (Bonemat's default)
    hounsfield,     ///< HU integrated, then converted to rho and E
};

/// Options of assign_bone_material.
struct BoneMaterialOptions {
    /// Calibration rho = a + b HU, g/cm^3. The default b = 0.0008 g/cm^3 per HU (a = 0) gives
    /// 1.2 g/cm^3 at 1500 HU, the order of cortical bone; use the phantom's calibration of the scan.
    double calibration_a = 0;      ///< g/cm^3
    double calibration_b = 0.0008; ///< g/cm^3 per HU
    /// Density-modulus power law E = c rho^d, MPa with rho in g/cm^3. Default: Morgan, Bayraktar
    /// and Keaveny, "Trabecular bone modulus-density relationships depend on anatomic site",
    /// J Biomech 36, 2003, femoral neck: E = 6850 rho_app^1.49.
    double power_c = 6850; ///< MPa
    double power_d = 1.49; ///< dimensionless, > 0
    double min_youngs_modulus = 1; ///< MPa, > 0: floor of every element's modulus (air, marrow, fat)
    double poisson_ratio = 0.3;    ///< of every material, in (-1, 0.5)
    int gauss_points = 4;          ///< Gauss-Legendre points per axis of each hex, 1 to 10
    /// Materials written: equal-width bins in E from the smallest to the largest element modulus;
    /// a bin's modulus is the mean E of its elements, its density their mean rho; empty bins are
    /// dropped. 1 to 1000.
    int bins = 10;
    MaterialIntegration integrate = MaterialIntegration::youngs_modulus;
    /// Largest share (0 to 1) of integration points that may fall outside the CT; those points are
    /// left out of their element's mean (an element with none inside gets min_youngs_modulus).
    double max_outside_fraction = 0.01;
};

/// One material bin.
struct MaterialBin {
    double youngs_modulus = 0; ///< MPa, mean of the elements' moduli
    double density = 0;        ///< g/cm^3, mean of the elements' densities (>= 0)
    std::vector<int> elements; ///< 0-based element indices, ascending
};

/// What assign_bone_material found.
struct BoneMaterialResult {
    std::vector<double> youngs_modulus; ///< #E MPa per element
    std::vector<double> density;        ///< #E g/cm^3 per element: mean rho (>= 0)
    std::vector<double> hounsfield;     ///< #E mean HU per element
    std::vector<int> bin_of;            ///< #E index into bins
    std::vector<MaterialBin> bins;      ///< non-empty bins, by ascending modulus
    double inside_fraction = 1;         ///< share of integration points inside the CT
    /// The bins as FE materials MAT_1..MAT_n (density in t/mm^3), for FeExportOptions::materials.
    std::vector<io::FeMaterial> materials;
};

/// \brief Assigns each element of `mesh` a Young's modulus integrated from the CT `ct` (which
/// must be in the mesh's frame, mm) and groups the elements into material bins.
/// \throw InvalidInput if the options are out of range, the mesh has no element or a bad index,
/// or more than `max_outside_fraction` of the integration points lie outside the CT (the message
/// gives the share outside and both bounding boxes).
BoneMaterialResult assign_bone_material(const HexMesh& mesh, const io::ScalarImage& ct,
                                        const BoneMaterialOptions& options = {});

/// \brief Gauss-Legendre points and weights on [0, 1] (weights sum to 1), `n` from 1 to 10.
/// \throw InvalidInput for another `n`.
void gauss_legendre_unit(int n, std::vector<double>& points, std::vector<double>& weights);

} // namespace hexmap
