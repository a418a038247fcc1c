#pragma once
/// \file voxel_blocks.h
/// \brief A building-block template for a bone of any shape, from its occupancy on a coarse
/// grid of cubes, with a pillow layer under the surface.

#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"

namespace hexmap {

/// Options of make_voxel_blocks.
struct VoxelOptions {
    /// Edge of the grid's cubes in mm; 0: the bounding-box diagonal / 20, or smaller if blocks
    /// stay poor or the bone is not covered (size_attempts). Holes narrower than about one block (a foramen) close;
    /// wider ones stay open.
    double block_size = 0;
    /// mm, for the seeds; 0: block_size / 2, or less where the bone is more curved than that
    /// follows: the fitted blocks' faces lie a mean distance m (by area) from the surface, which
    /// falls with the square of the face size, so elements of block_size * sqrt(sag / m) (at
    /// least block_size / 6) lie about `sag` from it.
    double element_size = 0;
    /// mm, the mean distance (by area) of the surface from the faces of elements of the default
    /// size, > 0. Below `run`'s fit goal (0.1 mm): projection onto the bone takes the rest.
    double sag = 0.08;
    bool pillow = true;      ///< add the layer of blocks under the surface (pillow_blocks)
    /// Pillow thickness as a fraction of the block size, (0, 0.5).
    double pillow_thickness = 0.3;
    /// A fitted block is poor when its scaled Jacobian is below this, or its edge ratio (longest
    /// over shortest edge) above `poor_block_edge_ratio`: meshed and projected, it gives
    /// nearly flat or nearly collapsed elements (an inverted block is poor too). Grids and
    /// sizes are tried while blocks are poor (see try_shifted_grids, size_attempts). [0, 1).
    double poor_block_sj = 0.1;
    /// The chosen template's interior block vertices are then optimised towards this scaled
    /// Jacobian (the exterior vertices stay where the fit put them, on the bone; edge ratios
    /// kept to `poor_block_edge_ratio`; the seeds are those of the fitted blocks); kept unless
    /// it leaves more blocks inverted or poor, or a lower minimum. The fit repairs blocks only
    /// up to 0.2, and a template's blocks need room for the deformation of the mapping onto
    /// other bones: with the default templates of verse581 C5, verse561 L3 and the TLEM2 MRI
    /// right femur, the worst block went from 0.20 to 0.32, 0.30 and 0.30. [0, 1); 0: off.
    double polish_sj = 0.5;
    double poor_block_edge_ratio = 20.0; ///< see poor_block_sj, >= 1
    /// When the fit leaves blocks poor (see poor_block_sj), try again on the grid shifted by half
    /// a cube (along each principal axis, then all three) and keep the best attempt (fewest
    /// inverted blocks, then fewest poor ones, then the highest minimum scaled Jacobian).
    bool try_shifted_grids = true;
    /// -1: the grids as try_shifted_grids says; 0-4: only this one of them (0 unshifted, 1-3
    /// shifted by half a cube along the first, second, third principal axis, 4 along all three).
    int grid = -1;
    /// When the per-vertex repair of the fit leaves blocks inverted, move the vertices around
    /// them together (FitOptions::global_untangling) before another grid or size is tried.
    bool untangle_blocks = true;
    /// With the default block size (block_size 0): when blocks stay inverted or poor on every
    /// grid, or the blocks leave part of the bone out (see `coverage`), try again with cubes 0.8
    /// times as large, up to this many sizes in all. The first size without poor blocks that
    /// covers the bone is kept; if none is, the best: the fewest inverted blocks, then one that
    /// covers (of those, the fewest poor blocks), else the closest cover (then the fewest poor
    /// blocks), then the highest minimum.
    /// >= 1.
    int size_attempts = 6;
    /// With the default block size: every vertex of the bone's surface must lie within this
    /// many cube edges of the blocks. A part thinner than the cubes (a femoral shaft in cubes of
    /// a twentieth of the femur's length, a process of a vertebra) is left out, and its surface
    /// lies farther; a surface more curved than the cubes follow lies farther too (on femurs,
    /// the maximum was 0.37 cube edges at 8 mm, 0.46 at 11 mm and 0.86 at 14 mm; meshes from 8 mm cubes were valid on 14 of 14 femurs). > 0.
    double coverage = 0.4;
    /// With the default block size: a smaller size that gives more blocks than this (pillow
    /// blocks included) is kept only if no larger one was valid, and no smaller size is tried
    /// after it: the coverage is then the closest that this many blocks reach. (Phalanges take
    /// 450-850 blocks, femurs 550-2900, vertebrae 2000-6000: their processes and rims need cubes
    /// of about 2 mm.) >= 1.
    int max_blocks = 6000;
};

/// Outcome of make_voxel_blocks.
struct VoxelBlocksResult {
    BlockStructure blocks;      ///< fitted to the surface, seeded
    int core_blocks = 0;        ///< grid cubes kept
    int cells_inside = 0;       ///< cubes whose centre lies inside the surface
    int cells_added = 0;        ///< cubes added so that the structure's boundary is a manifold
    int cells_dropped = 0;      ///< cubes of smaller separate pieces, left out
    int pillow_blocks = 0;      ///< blocks of the pillow layer
    double min_scaled_jacobian = 0; ///< of the blocks returned (fitted, then polished)
    int inverted_blocks = 0;    ///< blocks returned with scaled Jacobian <= 0 (should be none)
    int poor_blocks = 0;        ///< blocks returned that are poor (VoxelOptions::poor_block_sj), inverted ones included
    double max_edge_ratio = 0;  ///< of the blocks returned
    double block_size = 0;      ///< mm, the cubes' edge (VoxelOptions::block_size or its default)
    Vec3 grid_shift = Vec3::Zero(); ///< of the grid kept, in cubes along the principal axes
    int attempts = 1;           ///< grids tried (see VoxelOptions::try_shifted_grids), over all sizes
    int sizes_tried = 1;        ///< block sizes tried (see VoxelOptions::size_attempts)
    /// mm, the largest distance from a vertex of the surface to the fitted blocks (parts left out).
    double uncovered = 0;
    double element_size = 0;    ///< mm, of the seeds (VoxelOptions::element_size or its default)
};

/// Makes a template for `surface` (closed, outward, mm): the cubes of a grid in the surface's
/// principal frame whose centres lie inside it, completed so that every grid vertex has a
/// manifold neighbourhood and no cavity is enclosed, reduced to its largest face-connected
/// piece; its staircase rounded off and given a pillow layer; then fitted onto the surface (a
/// smooth morph most of the way, exterior vertices onto the surface by displacement mapping,
/// the rest harmonically, poor blocks repaired), the pillow layer put back to its thickness
/// under the surface (refit_pillow_layer; kept unless more blocks are inverted, or as many and
/// more are poor) and the blocks repaired again. When the fit leaves blocks poor, shifted grids
/// are tried (VoxelOptions::try_shifted_grids). Last, the chosen template's interior vertices
/// are polished (VoxelOptions::polish_sj).
/// \throw InvalidInput for an empty surface or options out of range, or a block size so large
/// that no cube lies inside.
VoxelBlocksResult make_voxel_blocks(const TriangleSurface& surface, const VoxelOptions& options = {},
                                    const ProgressCallback& progress = {});

} // namespace hexmap
