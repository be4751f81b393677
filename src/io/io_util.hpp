// Private helpers shared by the readers and writers: strict, locale-independent number
// parsing, line and token cursors that track line numbers, and bounded formatting of bad
// tokens for error messages.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "bbw/error.hpp"

namespace bbw::io {

// The whole file as bytes. Throws ParseError(path, 0, ...) when it cannot be read.
std::string read_file(const std::string& path);

// The extension including the dot, lower-cased ("" when there is none).
std::string lower_extension(const std::string& path);

// Number parsing. Tokens must be consumed whole; a leading '+' is accepted.
enum class NumberStatus { ok, not_a_number, not_finite, out_of_range };
NumberStatus parse_double(std::string_view token, double& value);
NumberStatus parse_int(std::string_view token, long long& value);

// A token as it may appear in a message: quoted, non-printable bytes escaped, truncated.
std::string quote(std::string_view token);

// %.17g without the locale's say on the decimal point.
void append_double(std::string& out, double value);
void append_int(std::string& out, long long value);

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}
std::string_view trim(std::string_view s);

// Splits on whitespace into `tokens` (cleared first).
void split(std::string_view line, std::vector<std::string_view>& tokens);

// Iterates over the lines of a text ('\n' separated, a trailing '\r' dropped).
class LineCursor {
 public:
  explicit LineCursor(std::string_view text) : text_(text) {}
  // The next line; false at the end. line_number() is then the number of that line.
  bool next(std::string_view& line);
  long line_number() const { return line_; }
  // Bytes not yet returned: bounds how many more rows the file can hold.
  std::size_t remaining_bytes() const { return text_.size() - pos_; }
  std::size_t position() const { return pos_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  long line_ = 0;
};

// Iterates over whitespace-separated tokens, skipping comments that start with
// `comment` (when not '\0') and run to the end of the line.
class TokenCursor {
 public:
  TokenCursor(std::string_view text, char comment) : text_(text), comment_(comment) {}
  // The next token; false at the end. line() is then the token's line (at the end: the
  // last token's).
  bool next(std::string_view& token);
  // The next token without consuming it.
  bool peek(std::string_view& token);
  long line() const { return token_line_; }
  std::size_t remaining_bytes() const { return text_.size() - pos_; }

 private:
  void skip_space();
  std::string_view text_;
  char comment_;
  std::size_t pos_ = 0;
  long line_ = 1;
  long token_line_ = 0;
};

// How many rows of `min_bytes_per_row` bytes at least can fit into `available` bytes:
// guards allocations against headers that claim more elements than the file holds.
inline bool fits(long long rows, long long min_bytes_per_row, std::size_t available) {
  if (rows < 0) return false;
  if (min_bytes_per_row <= 0) return true;
  return static_cast<unsigned long long>(rows) <=
         static_cast<unsigned long long>(available) /
             static_cast<unsigned long long>(min_bytes_per_row);
}

// Largest element count we accept: indices are stored as int.
inline constexpr long long max_count = 0x7fffffffLL;

// Reads a coordinate, throwing ParseError naming `what` when the token is not a finite
// number.
double parse_coordinate(std::string_view token, const std::string& file, long line,
                        const std::string& what);

// Reads an integer, throwing ParseError naming `what` when it is not one.
long long parse_integer(std::string_view token, const std::string& file, long line,
                        const std::string& what);

// Byte order helpers for the binary formats.
bool host_is_little_endian();
void reverse_bytes(unsigned char* p, std::size_t n);

}  // namespace bbw::io
