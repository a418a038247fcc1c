#pragma once
/// \file report.h
/// \brief Pieces shared by every entry point of the chain (the command-line tool, batches,
/// workflows): reading inputs with their checks, and the JSON figures of reports.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"

namespace hexmap::workflow {

namespace fs = std::filesystem;
using json = nlohmann::json;

/// Reads and checks a surface (prepare_surface); its warnings, and one when its size suggests
/// other units than mm, go to `progress`; its figures into `*report` when given. With
/// `refuse_metres`, a surface less than 2 mm across (likely in metres) is refused instead.
/// \throw IoError, InvalidInput naming the file.
TriangleSurface load_surface(const fs::path& p, const ProgressCallback& progress, json* report,
                             bool refuse_metres = false);

/// Reads and checks blocks (check_blocks, inside-out blocks reordered when `reorder`); seeds
/// computed for `element_size` (mm; 0: the blocks' diagonal / 40) when the file has none.
/// \throw IoError, InvalidInput naming the file.
BlockStructure load_blocks(const fs::path& p, bool reorder, double element_size, const ProgressCallback& progress,
                           json* report);

/// A checksum of a file's bytes ("fnv1a64:" and 16 hex digits), to tell whether an input changed.
/// \throw IoError when the file cannot be read.
std::string file_checksum(const fs::path& p);

/// Writes JSON (indented) through a temporary file. \throw IoError.
void write_json(const fs::path& p, const json& j);
/// Reads a JSON file. \throw IoError naming the file when it cannot be read or parsed.
json read_json(const fs::path& p);

/// Why a run failed, from its log (the run's stderr): its last line that starts "hexmap: run
/// failed", "hexmap: error" or "hexmap: internal error", without "hexmap: "; empty when none.
std::string run_failure_line(const fs::path& log);

/// A length for messages: one decimal ("8.0 mm"), three significant digits below 1 mm.
std::string format_mm(double v);

/// JSON of a quality summary (without the per-element vector); element ids count from 0, as in
/// the mesh arrays; `inp_element` gives the id the element has in an Abaqus deck (from 1).
json quality_json(const QualitySummary& q);
/// JSON of distance statistics (mm).
json distance_json(const DistanceStats& s);
/// JSON of a surface fidelity.
json fidelity_json(const SurfaceFidelity& f);

/// Human-readable lines of quality summaries, in columns (one per summary, headed by `names`);
/// the surface rows for the summaries whose fidelity `f[i]` is given.
std::string quality_table(const std::vector<std::string>& names, const std::vector<QualitySummary>& q,
                          const std::vector<const SurfaceFidelity*>& f);

/// What the surfaces' topology says when a run falls short: a template whose surface has more
/// or fewer handles (genus: tunnels through the bone, a foramen or a gap a segmentation left or
/// closed) than the target's has blocks across air or none in bone where they differ, which no
/// projection or optimisation undoes. When the genera agree or are unknown (an open surface),
/// only a mesh with at least 0.1% of its `elements` in air gets a hint, about that. `fidelity`
/// (may be null) adds where the mesh fills air.
std::string topology_hint(int template_genus, int target_genus, const SurfaceFidelity* fidelity,
                          std::size_t elements);

} // namespace hexmap::workflow
