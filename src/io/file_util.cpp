// File access, number parsing and formatting shared by every reader and writer.
#include <fcntl.h>
#include <locale.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <system_error>
#include <utility>

#include "bbw/io.hpp"
#include "io/io_util.hpp"

namespace bbw::io {

namespace {

// from_chars takes no '+': drops one, but not one before another sign ("+-1", "++1").
// False when the token cannot be a number: nothing left, or a sign after the '+'.
bool strip_plus_sign(std::string_view& token) {
  if (!token.empty() && token.front() == '+') {
    token.remove_prefix(1);
    if (!token.empty() && (token.front() == '-' || token.front() == '+')) return false;
  }
  return !token.empty();
}

}  // namespace

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ParseError(path, 0, "is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(path, 0, std::string("cannot open file: ") + std::strerror(errno));
  std::string data;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size > 0) {
    data.resize(static_cast<std::size_t>(size));
    in.read(data.data(), size);
    if (in.gcount() != size) throw ParseError(path, 0, "cannot read file");
  } else {
    // Not seekable (a pipe): read it as a stream.
    in.clear();
    data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return data;
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

NumberStatus parse_double(std::string_view token, double& value) {
  if (!strip_plus_sign(token)) return NumberStatus::not_a_number;
  const char* first = token.data();
  const char* last = first + token.size();
  auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec == std::errc::result_out_of_range) {
    // Decide overflow from underflow with strtod in the "C" locale; tiny values become 0.
    std::string copy(token);
    locale_t c_locale = newlocale(LC_NUMERIC_MASK, "C", static_cast<locale_t>(0));
    if (c_locale == static_cast<locale_t>(0)) return NumberStatus::out_of_range;
    const double v = strtod_l(copy.c_str(), nullptr, c_locale);
    freelocale(c_locale);
    if (!std::isfinite(v)) return NumberStatus::out_of_range;
    value = v;
    return NumberStatus::ok;
  }
  if (ec != std::errc() || ptr != last) return NumberStatus::not_a_number;
  if (!std::isfinite(value)) return NumberStatus::not_finite;
  return NumberStatus::ok;
}

NumberStatus parse_int(std::string_view token, long long& value) {
  if (!strip_plus_sign(token)) return NumberStatus::not_a_number;
  const char* first = token.data();
  const char* last = first + token.size();
  auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec == std::errc::result_out_of_range) return NumberStatus::out_of_range;
  if (ec != std::errc() || ptr != last) return NumberStatus::not_a_number;
  return NumberStatus::ok;
}

std::string quote(std::string_view token) {
  constexpr std::size_t max_shown = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < max_shown; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      static constexpr char hex[] = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (token.size() > max_shown) out += "...";
  out += "'";
  return out;
}

void append_double(std::string& out, double value) {
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::general, 17);
  out.append(buf, ec == std::errc() ? ptr : buf);
}

void append_int(std::string& out, long long value) {
  char buf[32];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, value);
  out.append(buf, ec == std::errc() ? ptr : buf);
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

void split(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
}

bool LineCursor::next(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  std::size_t end = text_.find('\n', pos_);
  if (end == std::string_view::npos) end = text_.size();
  line = text_.substr(pos_, end - pos_);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  pos_ = end < text_.size() ? end + 1 : end;
  ++line_;
  return true;
}

void TokenCursor::skip_space() {
  while (pos_ < text_.size()) {
    const char c = text_[pos_];
    if (c == '\n') {
      ++line_;
      ++pos_;
    } else if (is_space(c)) {
      ++pos_;
    } else if (comment_ != '\0' && c == comment_) {
      while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    } else {
      break;
    }
  }
}

bool TokenCursor::next(std::string_view& token) {
  skip_space();
  if (pos_ >= text_.size()) return false;
  const std::size_t start = pos_;
  while (pos_ < text_.size() && !is_space(text_[pos_]) &&
         !(comment_ != '\0' && text_[pos_] == comment_)) {
    ++pos_;
  }
  token = text_.substr(start, pos_ - start);
  token_line_ = line_;
  return true;
}

bool TokenCursor::peek(std::string_view& token) {
  skip_space();
  const std::size_t pos = pos_;
  const long token_line = token_line_;
  const bool ok = next(token);
  pos_ = pos;
  token_line_ = token_line;
  return ok;
}

double parse_coordinate(std::string_view token, const std::string& file, long line,
                        const std::string& what) {
  double v = 0.0;
  switch (parse_double(token, v)) {
    case NumberStatus::ok:
      return v;
    case NumberStatus::not_finite:
    case NumberStatus::out_of_range:
      throw ParseError(file, line, what + ": coordinate " + quote(token) + " is not finite");
    case NumberStatus::not_a_number:
      break;
  }
  throw ParseError(file, line, what + ": expected a number, got " + quote(token));
}

long long parse_integer(std::string_view token, const std::string& file, long line,
                        const std::string& what) {
  long long v = 0;
  switch (parse_int(token, v)) {
    case NumberStatus::ok:
      return v;
    case NumberStatus::out_of_range:
    case NumberStatus::not_finite:
      throw ParseError(file, line, what + ": integer " + quote(token) + " is out of range");
    case NumberStatus::not_a_number:
      break;
  }
  throw ParseError(file, line, what + ": expected an integer, got " + quote(token));
}

bool host_is_little_endian() {
  return std::endian::native == std::endian::little;
}

void reverse_bytes(unsigned char* p, std::size_t n) {
  for (std::size_t i = 0; i < n / 2; ++i) std::swap(p[i], p[n - 1 - i]);
}

}  // namespace bbw::io

namespace bbw {

namespace {

std::string errno_text(int err) {
  return std::strerror(err);
}

// Writes all of `contents` to fd; returns 0 or the errno of the failure.
int write_all(int fd, const std::string& contents) {
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    done += static_cast<std::size_t>(n);
  }
  return 0;
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& contents) {
  namespace fs = std::filesystem;
  if (path.empty()) throw Error("cannot write '': empty path");
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string base = target.filename().string();
  if (base.empty() || base == "." || base == "..") {
    throw Error("cannot write '" + path + "': not a file name");
  }

  // A random name in the target's directory (same file system, so rename is atomic);
  // O_EXCL retries on the rare collision. Created 0666 so the umask applies as usual.
  std::random_device rd;
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; attempt < 16 && fd < 0; ++attempt) {
    char suffix[24];
    std::snprintf(suffix, sizeof suffix, ".%08x%08x", rd(), rd());
    tmp = (dir / ("." + base + ".tmp" + suffix)).string();
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) {
    throw Error("cannot write '" + path + "': cannot create a temporary file in '" + dir.string() +
                "': " + errno_text(errno));
  }

  int err = write_all(fd, contents);
  if (err == 0 && ::fsync(fd) != 0) err = errno;
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err == 0 && std::rename(tmp.c_str(), path.c_str()) != 0) err = errno;
  if (err != 0) {
    ::unlink(tmp.c_str());
    throw Error("cannot write '" + path + "': " + errno_text(err));
  }
}

}  // namespace bbw
