// model::RethrowAsInputError: which exceptions count as bad input.

#include "model/error.h"

#include <gtest/gtest.h>

#include <new>
#include <stdexcept>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "model_test_util.h"

namespace qcar::model {
namespace {

using testing::ExpectErrorAt;

template <class Throw>
InputError Mapped(Throw&& thrower) {
  try {
    try {
      thrower();
    } catch (...) {
      RethrowAsInputError("data.json", "axes[0]");
    }
  } catch (const InputError& error) {
    return error;
  }
  ADD_FAILURE() << "not mapped to an InputError";
  return InputError("", 0, "", "");
}

TEST(RethrowAsInputError, LibraryErrorsThatInputCausesBecomeInputErrors) {
  ExpectErrorAt(Mapped([] { (void)nlohmann::json("text").get<double>(); }), "data.json", 0, "axes[0]",
                "unexpected JSON content: type must be number, but is string");
  ExpectErrorAt(Mapped([] { (void)nlohmann::json::array().at(3); }), "data.json", 0, "axes[0]",
                "unexpected JSON content: array index 3 is out of range");
  ExpectErrorAt(Mapped([] { throw std::bad_alloc(); }), "data.json", 0, "axes[0]", "out of memory");
  ExpectErrorAt(Mapped([] { std::string().reserve(std::string().max_size() + 1); }), "data.json", 0, "axes[0]",
                "too large to allocate");
  ExpectErrorAt(Mapped([] { (void)std::stoi("abc"); }), "data.json", 0, "axes[0]", "expected a number (stoi)");
  ExpectErrorAt(Mapped([] { throw std::invalid_argument("fewer distinct x values"); }), "data.json", 0, "axes[0]",
                "fewer distinct x values");
  ExpectErrorAt(Mapped([] { (void)std::stoi("99999999999"); }), "data.json", 0, "axes[0]", "out of range");
  // An InputError keeps its own location.
  ExpectErrorAt(Mapped([] { throw InputError("other.csv", 7, "force", "nan"); }), "other.csv", 7, "force", "nan");
}

TEST(RethrowAsInputError, EverythingElseIsABugAndPassesThrough) {
  auto passes = [](auto thrower) {
    try {
      try {
        thrower();
      } catch (...) {
        RethrowAsInputError("data.json", "");
      }
    } catch (const InputError&) {
      return false;
    } catch (...) {
      return true;
    }
    return false;
  };
  EXPECT_TRUE(passes([] { throw std::logic_error("invariant broken"); }));
  EXPECT_TRUE(passes([] { throw std::runtime_error("unexpected"); }));
  EXPECT_TRUE(passes([] { throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again)); }));
  EXPECT_TRUE(passes([] { throw 42; }));
}

TEST(CurrentInputError, ReturnsTheMappedError) {
  try {
    throw std::invalid_argument("bad coefficient");
  } catch (...) {
    const InputError error = CurrentInputError("spec.json", "run 3");
    ExpectErrorAt(error, "spec.json", 0, "run 3", "bad coefficient");
  }
}

}  // namespace
}  // namespace qcar::model
