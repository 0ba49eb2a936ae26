#pragma once
// Typed errors for every layer. Library code throws these and never terminates the
// program; app/ catches surfwrap::Error and shows what() as one clear line.
#include <stdexcept>
#include <string>

namespace surfwrap {

class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/// A file could not be opened, read or written (missing path, permissions, disk full).
class IoError : public Error {
public:
  using Error::Error;
};

/// A file was read but its content is corrupt, truncated or not what its format says.
class FormatError : public Error {
public:
  using Error::Error;
};

/// A parameter or argument is out of range or inconsistent (inverted range, empty paint...).
class ValueError : public Error {
public:
  using Error::Error;
};

/// The operation would need more memory than allowed; thrown before allocating.
class ResourceError : public Error {
public:
  using Error::Error;
};

/// A format, voxel type or feature this build does not support.
class UnsupportedError : public Error {
public:
  using Error::Error;
};

/// The user cancelled a long operation through its Progress object.
class CancelledError : public Error {
public:
  CancelledError() : Error("cancelled by the user") {}
};

}  // namespace surfwrap
