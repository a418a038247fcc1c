#pragma once
/// \file manifest.h
/// \brief A cohort's manifest: which surfaces to mesh with one template, and how.
///
/// A CSV file with a header row naming its columns (any order, names case-insensitive):
///   subject   required; letters, digits, '.', '_', '-' (it names the subject's folder); unique
///   surface   required; the subject's bone surface, relative to the manifest's folder unless absolute
///   side      optional; `left` or `right` (with a template side, a subject of the other side is
///             mirrored in ManifestOptions::side_mirror_axis)
///   mirror    optional; `x`, `y` or `z`: mirror this subject in that axis (overrides `side`)
///   options   optional; more `hexmap run` options for this subject, separated by spaces
///   ct        optional; the subject's CT volume (relative like `surface`), for a study whose bone
///             material comes from CT (study.h)
/// Fields may be quoted ("a, b"; "" for a quote). Blank lines and lines starting with '#' are skipped.

#include <filesystem>
#include <string>
#include <vector>

namespace hexmap::workflow {

namespace fs = std::filesystem;

/// One subject of a manifest.
struct ManifestEntry {
    std::string subject;
    fs::path surface;                 ///< absolute
    std::string side;                 ///< "", "left" or "right"
    int mirror_axis = -1;             ///< -1 none; 0, 1, 2 for x, y, z (resolved from `side` too)
    std::vector<std::string> options; ///< extra run options
    fs::path ct;                      ///< absolute, or empty
    int line = 0;                     ///< in the manifest, from 1
};

/// Options of read_manifest.
struct ManifestOptions {
    std::string template_side;  ///< "", "left" or "right": the side the template's bone is from
    int side_mirror_axis = 0;   ///< the axis across the body (0 x, 1 y, 2 z), for subjects of the other side
};

/// A read manifest.
struct Manifest {
    fs::path file; ///< absolute
    std::vector<ManifestEntry> subjects;
};

/// Reads a manifest. \throw IoError when it cannot be read; InvalidInput naming the file and
/// line for a missing column, an empty or repeated subject, a bad side or axis, a subject with
/// a side when no template side is given, or no subject at all.
Manifest read_manifest(const fs::path& file, const ManifestOptions& options = {});

} // namespace hexmap::workflow
