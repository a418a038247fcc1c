#pragma once
/// \file connectivity_hash.h
/// \brief A fingerprint of a hex mesh's numbering: equal strings, same node and element ids.

#include <string>

#include "hexmap/core/blocks.h"

namespace hexmap {

/// \brief FNV-1a (64 bit) over the node count, the element count and each element's 8 node ids
/// in order, each value taken as 8 bytes, little-endian (unsigned 64-bit). Coordinates and block
/// ids do not enter: meshes of two subjects with the same numbering hash alike.
/// \return "fnv1a64:" followed by 16 lower-case hexadecimal digits.
[[nodiscard]] std::string connectivity_hash(const HexMesh& mesh);

} // namespace hexmap
