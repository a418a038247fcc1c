#include "hexmap/io/npy.h"

#include <bit>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"

namespace hexmap::io {

void write_npy(const std::filesystem::path& path, const std::vector<double>& values,
               const std::vector<std::size_t>& shape)
{
    std::size_t count = 1;
    std::string dims;
    for (std::size_t d : shape) {
        count *= d;
        dims += std::to_string(d) + ", ";
    }
    if (shape.size() > 1)
        dims.erase(dims.size() - 2); // "(2, 3)", but "(2,)" for one dimension
    else if (shape.size() == 1)
        dims.pop_back();
    if (count != values.size())
        throw InvalidInput(path.string() + ": " + std::to_string(values.size()) + " values for an array of " +
                           std::to_string(count));
    std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + dims + "), }";
    // Magic (6) + version (2) + header length (2) + header + '\n', a multiple of 64 bytes.
    const std::size_t unpadded = 10 + header.size() + 1;
    header.append((64 - unpadded % 64) % 64, ' ');
    header.push_back('\n');
    if (header.size() > 65535)
        throw InvalidInput(path.string() + ": too many dimensions for a .npy 1.0 header");
    write_atomically(path, [&](const std::filesystem::path& tmp) {
        std::ofstream out(tmp, std::ios::binary);
        const unsigned char head[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0,
                                        static_cast<unsigned char>(header.size() & 0xff),
                                        static_cast<unsigned char>(header.size() >> 8)};
        out.write(reinterpret_cast<const char*>(head), sizeof head);
        out.write(header.data(), static_cast<std::streamsize>(header.size()));
        if constexpr (std::endian::native == std::endian::little) {
            out.write(reinterpret_cast<const char*>(values.data()),
                      static_cast<std::streamsize>(values.size() * sizeof(double)));
        } else {
            for (double v : values) {
                std::uint64_t bits = 0;
                std::memcpy(&bits, &v, sizeof bits);
                char b[8];
                for (int k = 0; k < 8; ++k)
                    b[k] = static_cast<char>((bits >> (8 * k)) & 0xffu);
                out.write(b, 8);
            }
        }
        out.close();
        if (!out)
            throw IoError(path.string() + ": cannot write");
    });
}

} // namespace hexmap::io
