// Private helper shared by the JSON readers (handles, poses).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace bbw::io {

// Parses JSON text (comments allowed). Throws ParseError(path, line, "invalid JSON ...")
// with nlohmann's reason, the line of the error when known and 0 otherwise.
nlohmann::json parse_json(const std::string& path, std::string_view text);

}  // namespace bbw::io
