#pragma once
/// \file atomic_file.h
/// \brief Writing a file through a temporary beside it, renamed into place on success.

#include <filesystem>
#include <functional>

namespace hexmap::io {

/// Calls `write(tmp)` with a temporary path in the directory of `target`, then renames the
/// temporary onto `target`. If `write` throws, the temporary is removed and the exception
/// passes on; `target` is then untouched.
/// \throw IoError if the rename fails.
void write_atomically(const std::filesystem::path& target,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

} // namespace hexmap::io
