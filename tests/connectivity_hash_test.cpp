// The connectivity hash: equal for equal numbering, different for any change of it.
#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/quality/connectivity_hash.h"
#include "hexmap/algorithms/registration/mirror.h"

namespace hexmap {
namespace {

HexMesh box_mesh()
{
    const BlockStructure b = test::make_box_blocks(3, 2, 2, Vec3(0, 0, 0), Vec3(3, 2, 2));
    return {b.points, b.blocks, {}};
}

TEST(ConnectivityHash, EqualForEqualNumberingWhateverTheCoordinates)
{
    const HexMesh a = box_mesh();
    HexMesh b = a;
    for (Vec3& p : b.points)
        p = 2.5 * p + Vec3(1, -4, 9);
    b.block_of.assign(b.elements.size(), 3);
    EXPECT_EQ(connectivity_hash(a), connectivity_hash(b));
    const std::string h = connectivity_hash(a);
    ASSERT_EQ(h.size(), 8u + 16u);
    EXPECT_EQ(h.rfind("fnv1a64:", 0), 0u);
    EXPECT_EQ(h.find_first_not_of("0123456789abcdef", 8), std::string::npos) << h;
}

TEST(ConnectivityHash, ChangesWhenElementsOrTheirNodesSwap)
{
    const HexMesh a = box_mesh();
    HexMesh swapped_elements = a;
    std::swap(swapped_elements.elements[0], swapped_elements.elements[1]);
    HexMesh swapped_nodes = a;
    std::swap(swapped_nodes.elements[2][3], swapped_nodes.elements[2][6]);
    HexMesh extra_node = a;
    extra_node.points.push_back(Vec3::Zero());
    const std::string h = connectivity_hash(a);
    EXPECT_NE(connectivity_hash(swapped_elements), h);
    EXPECT_NE(connectivity_hash(swapped_nodes), h);
    EXPECT_NE(connectivity_hash(extra_node), h);
    EXPECT_NE(connectivity_hash(swapped_elements), connectivity_hash(swapped_nodes));
}

// A mirrored mesh lists each element's nodes in mirrored local order: its hash differs until it
// is mirrored back.
TEST(ConnectivityHash, MirroredMeshHashesAlikeOnceMirroredBack)
{
    const HexMesh a = box_mesh();
    HexMesh m = a;
    mirror_hexes(m.points, m.elements, 0);
    EXPECT_NE(connectivity_hash(m), connectivity_hash(a));
    mirror_hexes(m.points, m.elements, 0);
    EXPECT_EQ(connectivity_hash(m), connectivity_hash(a));
}

// The documented definition, computed here by hand for a one-element mesh.
TEST(ConnectivityHash, FollowsTheDocumentedDefinition)
{
    HexMesh m;
    m.points.assign(8, Vec3::Zero());
    m.elements = {Hex{0, 1, 2, 3, 4, 5, 6, 7}};
    std::uint64_t h = 14695981039346656037ull;
    auto add = [&h](std::uint64_t v) {
        for (int b = 0; b < 8; ++b) {
            h ^= (v >> (8 * b)) & 0xff;
            h *= 1099511628211ull;
        }
    };
    add(8);
    add(1);
    for (int k = 0; k < 8; ++k)
        add(static_cast<std::uint64_t>(k));
    char want[32];
    std::snprintf(want, sizeof want, "fnv1a64:%016llx", static_cast<unsigned long long>(h));
    EXPECT_EQ(connectivity_hash(m), want);
}

} // namespace
} // namespace hexmap
