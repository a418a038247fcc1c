#pragma once
/// \file errors.h
/// \brief Exceptions thrown by hexmap for bad input and failed IO.
///
/// Expected non-success of an algorithm (ICP did not converge, a goal not met) is not an
/// exception: it is a field of that algorithm's result struct.

#include <stdexcept>
#include <string>

namespace hexmap {

/// Base of every exception hexmap throws on purpose.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The input data are unusable (wrong cell type, non-finite coordinates, empty surface...).
class InvalidInput : public Error {
public:
    using Error::Error;
};

/// A file could not be opened, read, parsed or written. The message names the file.
class IoError : public Error {
public:
    using Error::Error;
};

} // namespace hexmap
