#pragma once
/// \file figures.h
/// \brief Off-screen pictures of blocks, meshes and quality histograms (VTK, PNG).
///
/// Debian's VTK renders through X: without a display, run the caller under `xvfb-run`.

#include <filesystem>
#include <string>
#include <vector>

#include "hexmap/core/blocks.h"
#include "hexmap/core/surface.h"

namespace hexmap::render {

/// Size of a picture in pixels.
struct FigureOptions {
    int width = 1200;
    int height = 900;
};

/// True when a picture can be rendered here (an X display is set).
bool display_available();

/// The target surface (grey) with the block structure drawn over it (edges in blue, faces
/// translucent). \throw IoError if the PNG cannot be written or nothing can be rendered.
void render_blocks_on_surface(const std::filesystem::path& png, const TriangleSurface& surface,
                              const BlockStructure& blocks, const FigureOptions& options = {});

/// The mesh boundary coloured by the scaled Jacobian of its elements, with a colour bar.
void render_mesh_quality(const std::filesystem::path& png, const HexMesh& mesh, const FigureOptions& options = {});

/// The bone surface coloured by each vertex's distance to the mesh (`distance`, mm, one per
/// surface vertex; the colour scale ends at `max_mm`, 0: at the largest distance), with a
/// colour bar: where the mesh misses the bone.
void render_surface_distance(const std::filesystem::path& png, const TriangleSurface& surface,
                             const std::vector<double>& distance, double max_mm = 0,
                             const FigureOptions& options = {});

/// Histograms of the scaled Jacobian (equal bins over [-1, 1]) side by side, one colour each.
void render_histograms(const std::filesystem::path& png, const std::vector<std::string>& names,
                       const std::vector<std::vector<std::size_t>>& histograms, const FigureOptions& options = {});

/// The mesh's boundary coloured by a value per node (a stress, MPa), with a colour bar called
/// `label`; the scale runs from 0 to `max_value` (<= 0: the largest value), higher values in its
/// top colour. \throw InvalidInput when `values` has not one value per node; IoError as above.
void render_mesh_field(const std::filesystem::path& png, const HexMesh& mesh, const std::vector<double>& values,
                       const std::string& title, const std::string& label, double max_value = 0,
                       const FigureOptions& options = {});

/// \brief A shape mode: the mesh's boundary three times side by side, at `mesh.points` minus
/// `factor` times `displacement`, at `mesh.points`, and plus it, all coloured by the length of the
/// displacement shown (factor times `displacement`, mm), in one view so that sizes compare.
/// \param displacement one vector per node, mm (one standard deviation of the mode, say).
/// \param name what is shown ("PC1"); \param factor how many times the displacement (2: 2 sd).
/// \throw InvalidInput when `displacement` has not one vector per node; IoError as above.
void render_shape_mode(const std::filesystem::path& png, const HexMesh& mesh, const std::vector<Vec3>& displacement,
                       const std::string& name, double factor = 2.0, const FigureOptions& options = {1800, 700});

} // namespace hexmap::render
