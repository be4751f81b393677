// Dense matrices: libigl's DMAT (ASCII and binary) and CSV.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "bbw/error.hpp"
#include "bbw/io.hpp"
#include "io/io_util.hpp"
#include "io/readers_text.hpp"

namespace bbw {

namespace {

// Parses a "cols rows" line.
void parse_dims(const std::string& path, long line_number, std::string_view line, long long& cols,
                long long& rows) {
  std::vector<std::string_view> tok;
  io::split(line, tok);
  if (tok.size() != 2) {
    throw ParseError(path, line_number,
                     "expected \"#cols #rows\", got " + std::to_string(tok.size()) + " values");
  }
  cols = io::parse_integer(tok[0], path, line_number, "column count");
  rows = io::parse_integer(tok[1], path, line_number, "row count");
  if (cols < 0 || rows < 0 || cols > io::max_count || rows > io::max_count) {
    throw ParseError(path, line_number,
                     "invalid size " + std::to_string(rows) + " x " + std::to_string(cols));
  }
}

std::string size_text(long long rows, long long cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

Eigen::MatrixXd read_binary_dmat(const std::string& path, std::string_view data,
                                 io::LineCursor& lines) {
  std::string_view line;
  if (!lines.next(line)) {
    throw ParseError(path, lines.line_number() + 1,
                     "binary DMAT: missing the \"#cols #rows\" line");
  }
  long long cols = 0, rows = 0;
  parse_dims(path, lines.line_number(), line, cols, rows);
  const std::size_t available = data.size() - lines.position();
  // rows and cols are below 2^31: the product fits in 64 bits, its byte count may not.
  const unsigned long long count = static_cast<unsigned long long>(rows) * cols;
  const bool too_short = count > available / 8;
  if (too_short || count * 8 != available) {
    const std::string needed =
        count <= (1ull << 60) ? std::to_string(count * 8) : std::to_string(count) + " x 8";
    throw ParseError(path, 0,
                     "binary DMAT of " + size_text(rows, cols) + " needs " + needed +
                         " bytes of data but the file has " + std::to_string(available) +
                         (too_short ? " (truncated)" : ""));
  }
  Eigen::MatrixXd W(rows, cols);
  const char* p = data.data() + lines.position();
  const bool swap = !io::host_is_little_endian();
  for (unsigned long long k = 0; k < count; ++k) {
    unsigned char b[8];
    std::memcpy(b, p + 8 * k, 8);
    if (swap) io::reverse_bytes(b, 8);
    double v;
    std::memcpy(&v, b, 8);
    if (!std::isfinite(v)) {
      throw ParseError(path, 0,
                       "value at row " + std::to_string(k % rows) + ", column " +
                           std::to_string(k / rows) + " is not finite");
    }
    W.data()[k] = v;  // column-major, as Eigen stores it
  }
  return W;
}

}  // namespace

Eigen::MatrixXd read_dmat(const std::string& path) {
  return io::read_dmat(path, io::read_file(path));
}

Eigen::MatrixXd io::read_dmat(const std::string& path, std::string_view data) {
  io::LineCursor lines(data);
  std::string_view line;
  if (!lines.next(line)) throw ParseError(path, 0, "empty file (expected \"#cols #rows\")");
  long long cols = 0, rows = 0;
  parse_dims(path, 1, line, cols, rows);

  if (cols == 0 && rows == 0) {
    // "0 0" alone is an empty ASCII matrix; followed by more, it announces binary data.
    if (io::trim(std::string_view(data).substr(lines.position())).empty()) {
      return Eigen::MatrixXd(0, 0);
    }
    return read_binary_dmat(path, data, lines);
  }

  const long long count = rows * cols;
  if (!io::fits(count, 2, lines.remaining_bytes() + 1)) {
    throw ParseError(path, 1,
                     "header declares " + size_text(rows, cols) + " = " + std::to_string(count) +
                         " values but the file is too short for them");
  }
  Eigen::MatrixXd W(rows, cols);
  io::TokenCursor cur(data, '\0');
  std::string_view tok;
  cur.next(tok);  // the header, parsed above
  cur.next(tok);
  for (long long k = 0; k < count; ++k) {
    if (!cur.next(tok)) {
      throw ParseError(path, cur.line(),
                       "unexpected end of file: the header declares " + size_text(rows, cols) +
                           " = " + std::to_string(count) + " values, got " + std::to_string(k));
    }
    double v = 0.0;
    switch (io::parse_double(tok, v)) {
      case io::NumberStatus::ok:
        break;
      case io::NumberStatus::not_a_number:
        throw ParseError(path, cur.line(), "expected a number, got " + io::quote(tok));
      default:
        throw ParseError(path, cur.line(), "value " + io::quote(tok) + " is not finite");
    }
    W.data()[k] = v;  // values come column by column, as Eigen stores them
  }
  if (cur.next(tok)) {
    throw ParseError(path, cur.line(),
                     "more values than the header's " + size_text(rows, cols) + " (found " +
                         io::quote(tok) + ")");
  }
  return W;
}

void write_dmat(const std::string& path, const Eigen::MatrixXd& W, bool binary) {
  std::string out;
  if (binary) {
    out = "0 0\n";
    io::append_int(out, W.cols());
    out += ' ';
    io::append_int(out, W.rows());
    out += '\n';
    const std::size_t header = out.size();
    out.resize(header + static_cast<std::size_t>(W.size()) * 8);
    char* p = out.data() + header;
    const bool swap = !io::host_is_little_endian();
    for (Eigen::Index k = 0; k < W.size(); ++k) {
      unsigned char b[8];
      const double v = W.data()[k];
      std::memcpy(b, &v, 8);
      if (swap) io::reverse_bytes(b, 8);
      std::memcpy(p + 8 * k, b, 8);
    }
  } else {
    out.reserve(static_cast<std::size_t>(W.size()) * 25 + 32);
    io::append_int(out, W.cols());
    out += ' ';
    io::append_int(out, W.rows());
    out += '\n';
    for (Eigen::Index k = 0; k < W.size(); ++k) {
      io::append_double(out, W.data()[k]);
      out += '\n';
    }
  }
  write_file_atomic(path, out);
}

void write_csv(const std::string& path, const Eigen::MatrixXd& W) {
  std::string out;
  out.reserve(static_cast<std::size_t>(W.size()) * 25);
  for (Eigen::Index i = 0; i < W.rows(); ++i) {
    for (Eigen::Index j = 0; j < W.cols(); ++j) {
      if (j > 0) out += ',';
      io::append_double(out, W(i, j));
    }
    out += '\n';
  }
  write_file_atomic(path, out);
}

}  // namespace bbw
