#pragma once
/// \file block_templates.h
/// \brief Building-block structures made automatically for a bone that has no template.

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/surface.h"

namespace hexmap {

/// Options of make_ogrid_blocks.
struct OgridOptions {
    int slabs = 8;             ///< slabs along the principal (long) axis, >= 1
    double inner_fraction = 0.45; ///< size of the centre block relative to the section's box (0, 1)
    double element_size = 0;   ///< mm, for the seeds; 0: seeds for about `elements` elements
    long long elements = 16000; ///< element count of the seeds when element_size is 0 (> 0)
};

/// An O-grid block structure for a long bone: slabs along its principal axis, each cross-section
/// a centre block and four blocks around it, sized to the bounding box of the surface points in
/// that section (in the principal frame). The outer vertices lie on the section's box corners,
/// so the structure roughly encloses the bone; map_blocks (onto the same surface) fits it.
/// \throw InvalidInput for options out of range or an empty surface.
BlockStructure make_ogrid_blocks(const TriangleSurface& surface, const OgridOptions& options = {});

/// IA-FEMesh's automatic block: one block on the bounding box of the surface in its principal
/// frame, seeded for `element_size` mm (0: the bounding-box diagonal / 30).
/// \throw InvalidInput for an empty surface.
BlockStructure make_box_block(const TriangleSurface& surface, double element_size = 0);

} // namespace hexmap

namespace hexmap {

/// Options of pillow_blocks.
struct PillowOptions {
    /// Thickness of the new layer as a fraction of the mean length of the exterior edges at each
    /// vertex, (0, 0.5).
    double thickness = 0.15;
    int layer_nodes = 2; ///< node count through the layer's thickness (>= 2)
    /// refit_pillow_layer only: an inner vertex at least half the thickness deep under its outer
    /// one whose edge to it leans less than this from the exterior's normal (degrees) stays
    /// where it is; 0: every inner vertex is placed. [0, 90).
    double refit_beyond_degrees = 0;
};

/// Pillowing (Mitchell & Tautges 1995): a layer of blocks is inserted under the exterior faces
/// of `blocks`, one new block per exterior face, the old exterior vertices staying where they
/// are and the rest of the structure moving inward. Afterwards no block edge where two
/// exterior faces meet at an angle lies on the surface inside a single element, so meshing a
/// smooth bone gives no element with two faces on the surface. Seeds are extended consistently.
/// \throw InvalidInput if the options are out of range or the structure has no seeds.
BlockStructure pillow_blocks(const BlockStructure& blocks, const PillowOptions& options = {});

/// Outcome of refit_pillow_layer.
struct PillowRefit {
    int inner_vertices = 0; ///< inner vertices of the layer
    int thin = 0;           ///< of them, less than half the thickness under their outer ones before
    /// Of them, left where they were: no room inside the bone (a wall thinner than the layer),
    /// or no exterior normal or edge at the outer vertex to measure from.
    int kept = 0;
    /// Of them, left where they were as deep and upright enough (PillowOptions::refit_beyond_degrees).
    int upright = 0;
    /// Before: the least depth of an inner vertex under its outer one, along the exterior's
    /// normal, as a fraction of the layer's thickness (negative: the layer folded over).
    double thinnest_before = 0;
};

/// Makes the pillow layer of a fitted structure as thick as pillow_blocks made it. Blocks
/// `first_pillow_block` onwards are those pillow_blocks added (inner face first, outer face on
/// the surface). Fitting moves the outer vertices onto the surface, by more than the layer's
/// thickness where the structure started far from it (the corners of a voxel staircase); the
/// inner vertices, spread from them smoothly, lag behind, and the layer's radial edges collapse.
/// Here each inner vertex goes the layer's thickness (`options.thickness` times the mean
/// exterior edge at the outer vertex) under its outer one along the exterior's vertex normal,
/// less where the bone is thinner (the point must lie inside `surface`, at least half that
/// depth from it, else the depth is reduced, and after 4 reductions the vertex stays); the rest
/// of the structure follows those moves as a harmonic field (finite-element Laplacian).
/// Exterior vertices do not move. (Resetting only the thin places was tried: on the femurs,
/// the blocks around them then kept the fit's uneven layer, and two meshes came out worse.)
/// \throw InvalidInput if the options are out of range, or a block from `first_pillow_block`
/// on has an exterior vertex on its inner face.
PillowRefit refit_pillow_layer(BlockStructure& blocks, int first_pillow_block, const SurfaceIndex& surface,
                               const PillowOptions& options = {});

/// Where a structure ends in a pillow layer: the index of its first pillow block, or -1 if it
/// has none. A structure has one when the blocks touching its exterior are exactly the last ones,
/// each with its outer face (vertices 4-7) exterior and its inner face (0-3) interior, as
/// pillow_blocks and `hexmap blocks` make them; a template drawn by hand (IA-FEMesh's) has none.
int pillow_layer_start(const BlockStructure& blocks);

/// The median depth of a pillow layer (blocks `first_pillow_block` onwards, see
/// pillow_layer_start) along the exterior's vertex normals, as a fraction of the mean exterior
/// edge at the outer vertices: PillowOptions::thickness as the structure has it. 0 if nothing
/// could be measured.
double pillow_layer_thickness(const BlockStructure& blocks, int first_pillow_block);

/// Seeds giving about `elements` elements once pillow_blocks (with `options`) has added its
/// layer: seeds_for_element_count with its target corrected for the layer's elements (three
/// fixed-point steps; the closest count wins).
std::vector<Seed> seeds_for_pillowed_count(const BlockStructure& blocks, long long elements,
                                           const PillowOptions& options = {});

/// Where a structure needs a pillow layer before meshing on a smooth bone.
struct PillowNeed {
    int blocks_with_two_exterior_faces = 0; ///< their elements along the shared edge get two faces on the surface
    int creases = 0; ///< exterior edges whose two faces' normals differ by more than the crease angle
    int exterior_edges = 0;
    /// A block with two exterior faces, or creases on more than a third of the exterior edges (a
    /// structure of boxes; a fine structure fitted to a bone has creases at sharp features only,
    /// fewer than a fifth of its edges on a vertebra, and a second layer would only thin its
    /// elements).
    [[nodiscard]] bool needed() const { return blocks_with_two_exterior_faces > 0 || 3 * creases > exterior_edges; }
};

/// Blocks with two or more exterior faces, and creases of the exterior (edges where the
/// normals of the two exterior faces differ by more than `crease_angle` degrees): elements
/// along either flatten when the exterior goes onto a smooth surface. None after pillow_blocks
/// of a structure fitted to a smooth surface.
PillowNeed pillow_need(const BlockStructure& blocks, double crease_angle = 50.0);

} // namespace hexmap
