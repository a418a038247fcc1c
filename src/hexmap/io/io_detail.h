#pragma once
/// \file io_detail.h
/// \brief Internals shared by the readers and writers of io.h (not part of the public API).

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <type_traits>

#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"

namespace hexmap::io::detail {

/// Throws IoError("<name>: <what>").
[[noreturn]] void fail(const std::string& name, const std::string& what);

/// Whole contents of a file. \throw IoError if it cannot be opened or read.
std::string read_file(const std::filesystem::path& path);

/// ASCII lower-case copy.
std::string lower(std::string_view s);

/// `s` quoted for an error message, shortened and with non-printable bytes escaped.
std::string shown(std::string_view s);

/// Shortest text that reads back as `v` ("2.5", "1", "1e-07").
std::string number_text(double v);

/// `a * b`, failing with "<name>: <what> is too large" on overflow or a negative operand.
std::int64_t checked_mul(std::int64_t a, std::int64_t b, const std::string& name, const char* what);

/// Name of a VTK cell type for messages ("tetra"), or "unknown".
const char* vtk_cell_type_name(long long type);

/// Reads a value of type T stored little-endian (`big == false`) or big-endian at `p`.
template <class T>
T load(const char* p, bool big)
{
    using U = std::conditional_t<sizeof(T) == 1, std::uint8_t,
              std::conditional_t<sizeof(T) == 2, std::uint16_t,
              std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
    std::uint64_t u = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i)
        u = (u << 8) | static_cast<unsigned char>(p[big ? i : sizeof(T) - 1 - i]);
    const auto bits = static_cast<U>(u);
    T v;
    std::memcpy(&v, &bits, sizeof(T));
    return v;
}

/// A text cursor over file contents with whitespace tokenising and error helpers.
class Cursor {
public:
    Cursor(std::string_view bytes, const std::string& name) : s_(bytes), name_(name) {}

    [[nodiscard]] bool at_end() const { return pos_ >= s_.size(); }
    [[nodiscard]] std::size_t pos() const { return pos_; }
    void set_pos(std::size_t p) { pos_ = p; }
    [[nodiscard]] std::size_t remaining() const { return s_.size() - pos_; }
    [[nodiscard]] std::string_view data() const { return s_; }
    [[nodiscard]] const std::string& name() const { return name_; }

    /// Skips spaces, tabs, CR, LF, FF, VT.
    void skip_ws();
    /// Next whitespace-delimited token, or empty at the end of the data.
    std::string_view token();
    /// Next token without consuming it.
    std::string_view peek_token();
    /// Next token; fails with "unexpected end of file, <what> expected" at the end.
    std::string_view expect_token(const char* what);
    /// True if the current line holds another token.
    [[nodiscard]] bool line_has_token() const;
    /// Consumes the rest of the current line and its line break.
    void skip_line();
    /// The rest of the current line without its line break (consumed).
    std::string_view line();
    /// Next token as a floating-point number.
    double number(const char* what);
    /// Next token as an integer.
    std::int64_t integer(const char* what);
    /// Next token as a count in [0, limit], with limit scaled from the data size.
    std::int64_t count(const char* what);
    /// The next `n` raw bytes (binary data). Fails if fewer remain.
    std::string_view bytes(std::size_t n, const char* what);

    /// Throws IoError "<name>: line L: <what>".
    [[noreturn]] void fail(const std::string& what) const;
    /// Throws IoError "<name>: <what>" (no position).
    [[noreturn]] void fail_plain(const std::string& what) const { detail::fail(name_, what); }

private:
    std::string_view s_;
    const std::string& name_;
    std::size_t pos_ = 0;
};

/// Parses a floating-point token; false if it is not one.
bool parse_double(std::string_view tok, double& out);
/// Parses an integer token; false if it is not one.
bool parse_int(std::string_view tok, std::int64_t& out);

/// A number as C or Fortran writes it (CalculiX's .frd and .dat); Fortran drops the E of a
/// three-digit exponent ("1.23456-100"). A value too small for a double reads as 0; one too
/// large, or not finite, is refused. Defined in read_frd.cpp.
bool parse_fortran_real(std::string_view s, double& out);

TriangleSurface parse_stl(std::string_view bytes, const std::string& name);
TriangleSurface parse_obj(std::string_view bytes, const std::string& name);
TriangleSurface parse_ply(std::string_view bytes, const std::string& name);
TriangleSurface parse_legacy_surface(std::string_view bytes, const std::string& name);
HexGrid parse_legacy_grid(std::string_view bytes, const std::string& name);

/// Writes `grid` as legacy VTK 4.2 ASCII to `path` (no atomic rename here).
void write_legacy_hex_grid_to(const std::filesystem::path& path, const HexGrid& grid, const std::string& name);
/// Writes `grid` as VTK XML unstructured grid to `path` (no atomic rename here).
void write_vtu_to(const std::filesystem::path& path, const HexGrid& grid, const std::string& name);
TriangleSurface read_vtp(const std::filesystem::path& path);
HexGrid read_vtu(const std::filesystem::path& path);

/// Checks indices, array sizes and finiteness of a grid about to be written.
void validate_grid_for_writing(const HexGrid& grid, const std::string& name);
/// Whether a cell array is written as int: named `Mesh_Seed` or ending in `_id`, all values integers.
bool write_as_int(const CellArray& a);
/// Checks that a surface has a triangle and in-range indices.
void check_surface(const TriangleSurface& s, const std::string& name);

} // namespace hexmap::io::detail
