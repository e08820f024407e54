#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rgbds {

// `text` with &, <, >, " and ' replaced by character references: safe as HTML element content and
// as a quoted attribute value.
std::string HtmlEscape(const std::string& text);

// Standard base64 (RFC 4648, with '=' padding), as data URIs carry binary data.
std::string Base64Encode(const std::vector<std::uint8_t>& bytes);

}  // namespace rgbds
