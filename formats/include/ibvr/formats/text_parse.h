// ibvr/formats/text_parse.h: strict text-to-number helpers and overflow-safe arithmetic for every
// text parser of ibvr (volume headers, transfer functions, view sets, command-line values). Safe
// for untrusted input: no exceptions, no locale dependence, no reads past the given view.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ibvr::formats::text {

// The whole of `text` (after trimming ASCII whitespace) must be one number; false otherwise.
// parseDouble accepts "nan"/"inf" only when `allow_non_finite` is set.
bool parseDouble(std::string_view text, double* out, bool allow_non_finite = false);
bool parseInt64(std::string_view text, int64_t* out);

std::string_view trim(std::string_view text);
std::string toLower(std::string_view text);
// Splits on any of `separators`, dropping empty pieces when `skip_empty`.
std::vector<std::string_view> split(std::string_view text, std::string_view separators, bool skip_empty);
bool endsWith(std::string_view text, std::string_view suffix);    // case-insensitive
bool startsWith(std::string_view text, std::string_view prefix);  // case-sensitive

// a * b and a + b without wrap-around; false on overflow.
bool mulOverflow(uint64_t a, uint64_t b, uint64_t* out);
bool addOverflow(uint64_t a, uint64_t b, uint64_t* out);

// A short, printable excerpt of untrusted text for error messages (control bytes escaped, capped).
std::string quoteForMessage(std::string_view text, size_t max_chars = 60);

// Reads a whole text file, refusing (before allocating) files larger than `max_bytes`; on failure
// *error says why, without the path ("not a regular file", the system's reason, the size).
bool readWholeFile(const std::string& path, uint64_t max_bytes, std::string* out, std::string* error);

}  // namespace ibvr::formats::text
