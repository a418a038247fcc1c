#pragma once
/// \file npy.h
/// \brief Writing NumPy `.npy` arrays (format version 1.0), for loading with `numpy.load`.

#include <cstddef>
#include <filesystem>
#include <vector>

namespace hexmap::io {

/// \brief Writes `values` as a NumPy array of shape `shape`: float64, little-endian, C order
/// (the last index varies fastest), format version 1.0 (a header padded with spaces so the data
/// start at a multiple of 64 bytes). An empty `shape` writes a 0-d array of one value.
/// \param values as many values as the product of `shape`.
/// \throw InvalidInput when the count does not match the shape; IoError when the file cannot be
/// written (no partial file is left).
void write_npy(const std::filesystem::path& path, const std::vector<double>& values,
               const std::vector<std::size_t>& shape);

} // namespace hexmap::io
