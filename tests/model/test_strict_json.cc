// The one strict JSON parser (model/strict_json.h): where each failure is
// reported, and that hostile nesting is rejected at the cap.

#include "model/strict_json.h"

#include <gtest/gtest.h>

#include <string>

#include "model/error.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using nlohmann::json;
using testing::CatchInputError;
using testing::ExpectErrorAt;

std::string Repeat(const std::string& s, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += s;
  return out;
}

// {"a": [[...[]...]]} with `arrays` nested arrays: depth arrays + 1.
std::string Nested(int arrays) {
  return "{\n\"a\":\n" + Repeat("[", arrays) + Repeat("]", arrays) + "\n}\n";
}

TEST(StrictJson, ParsesLikeNlohmann) {
  const std::string text = R"({"n": 1, "u": 18446744073709551615, "x": -2.5e-3, "s": "\u00e9", "a": [true, null, {}],
                               "tiny": 1e-400})";
  EXPECT_EQ(ParseJsonStrictly(text, "f.json"), json::parse(text));
}

TEST(StrictJson, NestingUpToTheCapIsFineOneMoreIsNot) {
  const json ok = ParseJsonStrictly(Nested(kMaxJsonDepth - 1), "deep.json");
  EXPECT_TRUE(ok["a"].is_array());
  const InputError error = CatchInputError([&] { ParseJsonStrictly(Nested(kMaxJsonDepth), "deep.json"); });
  ExpectErrorAt(error, "deep.json", 3, "a" + Repeat("[0]", kMaxJsonDepth - 1), "nested deeper than 64 levels");
}

// The issue's case: 10^5 levels in a 200 KB file (once minutes and 17.8 GB);
// and ten times that. The parse stops at level 65, so both are immediate.
TEST(StrictJson, HostileNestingIsRejectedAtTheCap) {
  for (int depth : {100000, 1000000}) {
    const std::string text = Repeat("[", depth) + Repeat("]", depth);
    ExpectErrorAt(CatchInputError([&] { ParseJsonStrictly(text, "hostile.json"); }), "hostile.json", 1,
                  Repeat("[0]", kMaxJsonDepth), "nested deeper than");
  }
}

TEST(StrictJson, WideIsNotDeep) {
  std::string text = "[";
  for (int i = 0; i < 100000; ++i) text += (i ? ",[1]" : "[1]");
  text += "]";
  EXPECT_EQ(ParseJsonStrictly(text, "wide.json").size(), 100000u);
}

TEST(StrictJson, DuplicateKeyNamesItsLineAndPath) {
  const std::string text = "{\n  \"axes\": [\n    {\"parameter\": \"a\"},\n    {\"parameter\": \"b\",\n"
                           "     \"parameter\": \"c\"}\n  ]\n}\n";
  ExpectErrorAt(CatchInputError([&] { ParseJsonStrictly(text, "spec.json"); }), "spec.json", 5,
                "axes[1].parameter", "duplicate field");
  // Equal keys in different objects are not duplicates.
  EXPECT_NO_THROW(ParseJsonStrictly(R"({"a": {"k": 1}, "b": {"k": 1}, "k": 2})", "f.json"));
}

TEST(StrictJson, NumberOverflowNamesItsLineAndField) {
  ExpectErrorAt(CatchInputError([&] { ParseJsonStrictly("{\"a\": 1,\n\"t_end\": 1e400}", "v.json"); }), "v.json", 2,
                "t_end", "number overflow: 1e400");
  ExpectErrorAt(CatchInputError([&] {
                  ParseJsonStrictly("{\"axes\": [{}, {\"range\":\n\n[-3e888, 1]}]}", "s.json");
                }),
                "s.json", 3, "axes[1].range[0]", "number overflow: -3e888");
  ExpectErrorAt(CatchInputError([&] { ParseJsonStrictly("[1, 2, 1e309]", "top.json"); }), "top.json", 1, "[2]",
                "beyond the range of a double");
}

TEST(StrictJson, SyntaxErrorNamesTheLineWithoutNlohmannsPrefix) {
  const InputError error = CatchInputError([&] { ParseJsonStrictly("{\n\"a\": 1,\n\"b\": ?\n}", "bad.json"); });
  ExpectErrorAt(error, "bad.json", 3, "", "invalid JSON");
  EXPECT_EQ(std::string(error.what()).find("[json.exception"), std::string::npos) << error.what();
  ExpectErrorAt(CatchInputError([&] { ParseJsonStrictly("", "empty.json"); }), "empty.json", 1, "", "invalid JSON");
}

TEST(StrictJson, FieldPaths) {
  EXPECT_EQ(JsonMember("", "degree"), "degree");
  EXPECT_EQ(JsonMember("stats", "r2"), "stats.r2");
  EXPECT_EQ(JsonElement("axes", 2), "axes[2]");
  EXPECT_EQ(JsonElement("", 0), "[0]");
}

}  // namespace
}  // namespace qcar::model
