#pragma once
/// \file study.h
/// \brief One finite-element study defined once on the template and solved on every subject
/// with CalculiX: regions, boundary conditions, loads (in the template's frame) and material.
///
/// A study file is JSON (units: mm, N, MPa):
/// \code{.json}
/// {
///   "name": "head_load",
///   "element_type": "c3d8i",
///   "material": {"youngs_modulus": 17000, "poisson_ratio": 0.3},
///   "regions": {
///     "DISTAL": {"end": {"axis": [0, 0, 1], "side": "min", "length": 40}},
///     "HEAD": {"sphere": {"center": [10, 20, 400], "radius": 22}, "nodes": "surface"}
///   },
///   "boundary": [{"region": "DISTAL", "fix": "xyz"}],
///   "loads": [{"region": "HEAD", "force": [0, 0, -2000]}]
/// }
/// \endcode
/// - `regions`: each named (a letter, then letters, digits, '_'), picked by one shape in the
///   template's frame (coordinates of the template surface): `box` {min, max}, `sphere` {center,
///   radius}, `half_space` {point, normal} (the side the normal points to), `end` {axis, side
///   "min"|"max", length} (within `length` of the lowest or highest node along the axis).
///   `"nodes": "surface"` keeps only nodes on the bone's surface (default `all`). Regions are picked
///   on the reference mesh (the template meshed on its own bone) and the ids used as they are on
///   every subject.
/// - `boundary`: a region's nodes held in the directions named (`x`, `y`, `z`). The directions
///   are the subject's own axes (those of its scan), not turned by the frame: a full clamp
///   (`xyz`, the default) is the same in any frame, but a roller along the template's shaft is
///   not carried (hold the region in every direction, or in axes common to every scan).
/// - `loads`: a total force (N) in the template's frame, turned into the subject's frame
///   (frame.h) and spread over the region's boundary faces by area (equally over its nodes
///   when it has no boundary face).
/// - `element_type`: c3d8 | c3d8r | c3d8i (default); the quadratic types are refused.
/// - Names the deck uses itself may not name regions: ALL, SURFACE, OUTER, BLOCK_n, BONE, MAT_n,
///   STUDY_HELD (every held node, whose total reaction is compared with the loads).
/// - `material`: one homogeneous linear-elastic material (MPa; `density` t/mm^3 optional), or
///   `{"ct": {"calibration": [a, b], "power": [c, d], "bins": 10, "poisson_ratio": 0.3,
///   "min_youngs_modulus": 1}}`: each subject's bone material from its CT (its manifest's `ct`
///   column, or `--ct`), integrated over each element (algorithms/material/bone_material.h:
///   rho = a + b HU g/cm^3, E = c rho^d MPa; defaults there), binned into materials.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hexmap/algorithms/material/bone_material.h"
#include "hexmap/algorithms/study/frame.h"
#include "hexmap/algorithms/study/regions.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"
#include "hexmap/io/fe_export.h"

namespace hexmap::workflow {

namespace fs = std::filesystem;

/// A region of a study: its name and shape.
struct StudyRegion {
    std::string name;
    RegionShape shape;
    RegionNodes nodes = RegionNodes::all;
};

/// Nodes of a region held in some directions.
struct StudyBoundary {
    std::string region;
    bool fix[3] = {true, true, true}; ///< x, y, z
};

/// A total force on a region, N, in the template's frame.
struct StudyLoad {
    std::string region;
    Vec3 force = Vec3::Zero();
};

/// A study, as read from its file.
struct Study {
    std::string name = "study";
    io::FeElementType element_type = io::FeElementType::c3d8i;
    double youngs_modulus = 17000; ///< MPa
    double poisson_ratio = 0.3;
    double density = 0;            ///< t/mm^3; 0: not written
    /// Material from each subject's CT instead of the homogeneous one (the calibration, power
    /// law, bins), when set.
    std::optional<BoneMaterialOptions> ct_material;
    std::vector<StudyRegion> regions;
    std::vector<StudyBoundary> boundary;
    std::vector<StudyLoad> loads;
};

/// Reads and checks a study file. \throw IoError (unreadable, not JSON), InvalidInput (a key
/// missing or of the wrong kind, an unknown region, no boundary condition), naming the file and
/// the key.
Study read_study(const fs::path& path);
/// The same from JSON; `name` is used in messages.
Study parse_study(const nlohmann::json& j, const std::string& name);

/// The study's regions picked on the reference mesh. \throw InvalidInput when a region is empty
/// (no node), naming it.
std::vector<io::FeRegion> pick_regions(const Study& study, const HexMesh& reference);

/// The regions picked on the reference, on a subject with the reference's numbering: the same
/// node and element ids, each face given by the local face of the subject's element with the same
/// four nodes (a mirrored subject lists an element's nodes in mirrored order).
/// \throw InvalidInput when the subject's numbering is not the reference's (other node or element
/// counts, an element with other nodes), naming the first difference.
std::vector<io::FeRegion> carry_regions(const std::vector<io::FeRegion>& regions, const HexMesh& reference,
                                        const HexMesh& subject);

/// The nodal forces of one load on a subject: (0-based node, force in N in the subject's frame).
/// The force is turned by `frame` and spread over the region's faces by area (each face's share
/// split equally over its four corners), or equally over its nodes when it has no face.
std::vector<std::pair<int, Vec3>> nodal_forces(const StudyLoad& load, const io::FeRegion& region,
                                               const HexMesh& subject, const SubjectFrame& frame);

/// A complete CalculiX input deck for the study on one subject: the mesh with the regions and the
/// material (write_abaqus), the frame as comments, one static step with the boundary conditions,
/// the loads, and the output requests (`materials` instead of the study's homogeneous one when
/// given, e.g. from the subject's CT) (displacements and reactions, stresses, strain energy;
/// totals of the reactions of every boundary region and of the strain energy in the .dat file).
/// \throw InvalidInput when the mesh does not have the reference's numbering (node count).
std::string study_deck(const Study& study, const std::vector<io::FeRegion>& regions, const HexMesh& subject,
                       const SubjectFrame& frame, const std::vector<io::FeMaterial>& materials = {});

/// Figures of one solved study.
struct StudyResult {
    bool converged = false;
    std::string message;            ///< why it did not converge, or empty
    double max_displacement = 0;    ///< largest |u| over the nodes, mm
    double von_mises_p50 = 0, von_mises_p95 = 0, von_mises_max = 0; ///< over the nodes, MPa
    double strain_energy = 0;       ///< total, N mm (mJ)
    Vec3 applied_force = Vec3::Zero(); ///< sum of the loads in the subject's frame, N
    Vec3 reaction = Vec3::Zero();   ///< sum of the reactions on the boundary regions, N
    double balance = 0;             ///< |reaction + applied| / |applied|
    SubjectFrame frame;
    struct Region {
        std::string name;
        int nodes = 0, elements = 0, faces = 0;
        double von_mises_p95 = 0;   ///< over the region's nodes, MPa
        double max_displacement = 0; ///< mm
    };
    std::vector<Region> regions;
    double seconds = 0;             ///< ccx's wall time
    int materials = 1;              ///< materials in the deck (bins of the CT material)
    double ct_inside_fraction = 1;  ///< share of integration points inside the CT (CT material)
};

/// JSON of a StudyResult (as written to study/results.json).
nlohmann::json to_json(const StudyResult& r);

/// Options of solve_study.
struct SolveStudyOptions {
    fs::path ccx;        ///< CalculiX binary; empty: HEXMAP_CCX or `ccx` on PATH
    int threads = 1;     ///< OMP_NUM_THREADS of ccx
    double timeout = 0;  ///< seconds; 0: none
    bool force = false;  ///< replace an earlier study folder
    fs::path ct;         ///< the subject's CT, for a study with CT material (Study::ct_material)
    /// Draws the results picture (`von_mises.png` from `results.vtu`); returns whether it was
    /// drawn. Supplied by the caller, so that rendering stays out of the library; empty: none.
    std::function<bool(const fs::path& results_vtu, const fs::path& png)> picture;
};

/// Solves the study on one subject: writes `outdir`/study.inp, runs ccx there, reads the results
/// and writes `outdir`/results.json, `outdir`/results.vtu (the mesh with point data
/// `displacement` (mm) and `von_mises` (MPa)) and, with `options.picture`, `outdir`/von_mises.png. The reference mesh gives the regions' ids and the
/// frame. Results of an earlier solve (results.json) are replaced only with `force`; an
/// unfinished one (no results.json) is replaced. \throw IoError (files), InvalidInput (numberings differ, a region empty); a run that does
/// not converge is a result (`converged` false), not an exception.
StudyResult solve_study(const Study& study, const HexMesh& reference, const HexMesh& subject, const fs::path& outdir,
                        const SolveStudyOptions& options = {}, const ProgressCallback& progress = {});

/// Options of run_cohort_study.
struct CohortStudyOptions {
    SolveStudyOptions solve;
    /// The mesh whose frame the study's coordinates are in, and on which its regions are picked.
    /// Empty: DIR/study/reference/mesh.vtu, made on first use by meshing the plan's template onto
    /// its own surface (run_subject with the template's own seeds).
    fs::path reference_mesh;
    std::vector<std::string> subjects; ///< those solved; empty: every subject of the plan
    /// Make the reference and pick the regions on it, then stop (a workflow's first job).
    bool reference_only = false;
};

/// One subject of a cohort study.
struct CohortStudySubject {
    std::string subject;
    /// "converged", "not_converged" (ccx failed; its log in the study folder), "no_mesh" (the run
    /// failed or is missing), "failed" (the study could not be set up: its message says why).
    std::string status;
    std::string message;
    StudyResult result;
};

/// Outcome of run_cohort_study.
struct CohortStudyResult {
    fs::path reference;                      ///< the reference mesh used
    std::vector<CohortStudySubject> subjects; ///< in plan order
    int converged = 0, not_converged = 0, no_mesh = 0, failed = 0;
    double seconds = 0;
};

/// Solves the study on every meshed subject of a cohort run's directory (DIR/plan.json,
/// DIR/subjects/<id>/mesh.vtu, as `hexmap batch` or the workflow write them) into
/// DIR/subjects/<id>/study/, one after the other; a subject that fails never stops the others.
/// 	hrow IoError (plan or reference unreadable), InvalidInput (the reference cannot be made, a
/// region is empty on it, a subject asked for is not in the plan).
CohortStudyResult run_cohort_study(const Study& study, const fs::path& dir, const CohortStudyOptions& options,
                                   const ProgressCallback& progress = {});

/// 0 when every subject asked for converged with its reactions balancing its loads to 1e-3 of
/// the load, else 8 (the study command's and batch's exit code for a study).
int study_exit_code(const CohortStudyResult& r);

} // namespace hexmap::workflow
