// Typed exceptions for bad input. The core never prints: it throws these (misuse, bad
// files, bad geometry) or returns a status (solver outcomes).
#pragma once

#include <stdexcept>
#include <string>

namespace bbw {

// Base of every error the library throws on bad input.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A file could not be read or parsed. what() reads "FILE:LINE: reason" (LINE omitted
// when it does not apply, e.g. binary files or a missing file).
class ParseError : public Error {
 public:
  ParseError(const std::string& file, long line, const std::string& reason)
      : Error(format(file, line, reason)), file_(file), line_(line), reason_(reason) {}
  const std::string& file() const { return file_; }
  long line() const { return line_; }
  const std::string& reason() const { return reason_; }

 private:
  static std::string format(const std::string& file, long line, const std::string& reason) {
    std::string s = file;
    if (line > 0) s.append(":").append(std::to_string(line));
    s.append(": ").append(reason);
    return s;
  }
  std::string file_;
  long line_;
  std::string reason_;
};

// Input that parsed but is invalid (a degenerate element, a handle off the domain, ...).
// The message names the element or handle.
class InvalidInput : public Error {
 public:
  using Error::Error;
};

// Long work (meshing, solving) stopped because its progress callback returned false (the
// user pressed Ctrl-C, cancelled in a viewer, or a time limit passed).
class Cancelled : public Error {
 public:
  using Error::Error;
};

// The work would need more memory than allowed (e.g. a factorisation larger than
// --max-memory); what() gives the estimate and the limit.
class ResourceLimit : public Error {
 public:
  using Error::Error;
};

}  // namespace bbw
