#pragma once
// The one JSON parser behind every qcar file reader (component models,
// vehicles, sweep specs). nlohmann's own parse() is too forgiving for files
// that people edit by hand and too fragile for hostile ones:
//  - a repeated key silently keeps the last value; here it is an error
//    naming the field, because a vehicle with two "sprung_mass" entries is a
//    mistake, not a choice;
//  - a number beyond double's range (1e400) throws out_of_range.406 without a
//    position; here it is an InputError naming the line and the field;
//  - nesting is bounded (kMaxJsonDepth): no qcar file goes deeper than about
//    five levels, and a 200 KB file of 10^5 nested brackets must cost
//    microseconds to reject, not minutes.
// The parse is a single pass (nlohmann's SAX interface with our builder):
// time and memory are linear in the input, whatever its shape.

#include <cstddef>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace qcar::model {

// Objects and arrays nested deeper than this are rejected.
inline constexpr int kMaxJsonDepth = 64;

// Parses `text` as one JSON document. Throws InputError naming `file`, the
// 1-based line and, where there is one, the field path ("axes[2].range") for
// a syntax error, a duplicate key, a number that overflows double, or
// nesting deeper than kMaxJsonDepth.
nlohmann::json ParseJsonStrictly(const std::string& text, const std::string& file);

// Field paths as messages show them: JsonMember("stats", "r2") is
// "stats.r2", JsonMember("", "degree") is "degree", JsonElement("axes", 2)
// is "axes[2]".
std::string JsonMember(const std::string& path, std::string_view key);
std::string JsonElement(const std::string& path, std::size_t index);

}  // namespace qcar::model
