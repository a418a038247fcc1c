#pragma once
/// \file progress.h
/// \brief How the library reports progress and warnings: through a callback, never by printing.

#include <functional>
#include <string>

namespace hexmap {

/// Kind of a message passed to a ProgressCallback.
enum class MessageKind {
    stage,   ///< a stage starts; `text` names it
    info,    ///< a figure or remark worth showing
    warning, ///< something the user should know (a hole in a surface, a repaired block)
};

/// Receives progress. May be empty (then nothing is reported). Called from the calling thread.
using ProgressCallback = std::function<void(MessageKind kind, const std::string& text)>;

/// Calls `cb` if it is set.
inline void report(const ProgressCallback& cb, MessageKind kind, const std::string& text)
{
    if (cb)
        cb(kind, text);
}

} // namespace hexmap
