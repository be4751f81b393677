// JSON parsing with our ParseError: the line, and nlohmann's reason without its prefix.
#include "io/json_util.hpp"

#include <algorithm>
#include <cstddef>

#include "bbw/error.hpp"

namespace bbw::io {
namespace {

using nlohmann::json;

// nlohmann's message without its "[json.exception.parse_error.101] " prefix.
std::string without_id(const std::string& what) {
  const std::size_t bracket = what.find("] ");
  return bracket == std::string::npos ? what : what.substr(bracket + 2);
}

// nlohmann reports "parse error at line L, column C: reason"; keep the reason and column.
std::string json_reason(const json::parse_error& e) {
  std::string what = e.what();
  const std::string marker = "parse error at line ";
  const std::size_t at = what.find(marker);
  if (at != std::string::npos) {
    const std::size_t column = what.find("column ", at);
    const std::size_t colon = what.find(": ", at);
    if (column != std::string::npos && colon != std::string::npos && column < colon) {
      return "invalid JSON at " + what.substr(column, colon - column) + ": " +
             what.substr(colon + 2);
    }
  }
  return "invalid JSON: " + without_id(what);
}

}  // namespace

json parse_json(const std::string& path, std::string_view text) {
  try {
    return json::parse(text, nullptr, /*allow_exceptions=*/true, /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    // e.byte is 1-based; count the newlines before it.
    const std::size_t end = std::min<std::size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    const long line = 1 + static_cast<long>(std::count(
                              text.begin(), text.begin() + static_cast<std::ptrdiff_t>(end), '\n'));
    throw ParseError(path, line, json_reason(e));
  } catch (const json::exception& e) {
    // E.g. "number overflow parsing '1e999'": no position is reported.
    throw ParseError(path, 0, "invalid JSON: " + without_id(e.what()));
  }
}

}  // namespace bbw::io
