// formats/src/text_parse.cpp: strict number parsing, overflow-safe arithmetic and bounded text-file
// reads (text_parse.h).
#include <ibvr/formats/text_parse.h>

#include <sys/stat.h>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace ibvr::formats::text {

static bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

std::string_view trim(std::string_view t) {
    while (!t.empty() && isSpace(t.front())) t.remove_prefix(1);
    while (!t.empty() && isSpace(t.back())) t.remove_suffix(1);
    return t;
}

std::string toLower(std::string_view t) {
    std::string s(t);
    for (char& c : s)
        if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
    return s;
}

bool parseDouble(std::string_view text, double* out, bool allow_non_finite) {
    text = trim(text);
    if (text.empty()) return false;
    // from_chars rejects a leading '+', which people do write ("+1.5"); accept it once.
    if (text.front() == '+') {
        text.remove_prefix(1);
        if (text.empty() || text.front() == '-' || text.front() == '+') return false;
    }
    double v = 0;
    auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec == std::errc::result_out_of_range) return false;
    if (ec != std::errc() || ptr != text.data() + text.size()) return false;
    if (!allow_non_finite && !std::isfinite(v)) return false;
    *out = v;
    return true;
}

bool parseInt64(std::string_view text, int64_t* out) {
    text = trim(text);
    if (!text.empty() && text.front() == '+') text.remove_prefix(1);
    if (text.empty()) return false;
    int64_t v = 0;
    auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || ptr != text.data() + text.size()) return false;
    *out = v;
    return true;
}

std::vector<std::string_view> split(std::string_view text, std::string_view seps, bool skip_empty) {
    std::vector<std::string_view> parts;
    size_t start = 0;
    for (size_t i = 0; i <= text.size(); ++i) {
        if (i == text.size() || seps.find(text[i]) != std::string_view::npos) {
            std::string_view piece = text.substr(start, i - start);
            if (!(skip_empty && piece.empty())) parts.push_back(piece);
            start = i + 1;
        }
    }
    return parts;
}

bool endsWith(std::string_view text, std::string_view suffix) {
    if (suffix.size() > text.size()) return false;
    return toLower(text.substr(text.size() - suffix.size())) == toLower(suffix);
}

bool startsWith(std::string_view text, std::string_view prefix) {
    return text.size() >= prefix.size() && text.substr(0, prefix.size()) == prefix;
}

bool mulOverflow(uint64_t a, uint64_t b, uint64_t* out) { return __builtin_mul_overflow(a, b, out); }
bool addOverflow(uint64_t a, uint64_t b, uint64_t* out) { return __builtin_add_overflow(a, b, out); }

std::string quoteForMessage(std::string_view text, size_t max_chars) {
    std::string s = "\"";
    size_t n = 0;
    for (char c : text) {
        if (n++ == max_chars) {
            s += "...";
            break;
        }
        unsigned char u = static_cast<unsigned char>(c);
        if (u >= 0x20 && u < 0x7f && c != '"' && c != '\\') {
            s += c;
        } else {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", u);
            s += buf;
        }
    }
    s += '"';
    return s;
}

bool readWholeFile(const std::string& path, uint64_t max_bytes, std::string* out, std::string* error) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        *error = std::strerror(errno);
        return false;
    }
    struct stat st {};
    if (::fstat(::fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        std::fclose(f);
        *error = "not a regular file";
        return false;
    }
    if (uint64_t(st.st_size) > max_bytes) {
        std::fclose(f);
        *error = "file is " + std::to_string(uint64_t(st.st_size)) + " bytes, more than the limit of " +
                 std::to_string(max_bytes);
        return false;
    }
    out->resize(size_t(st.st_size));
    size_t got = out->empty() ? 0 : std::fread(out->data(), 1, out->size(), f);
    bool read_error = std::ferror(f) != 0;
    std::fclose(f);
    if (read_error || got != out->size()) {
        *error = "read error";
        return false;
    }
    return true;
}

}  // namespace ibvr::formats::text
