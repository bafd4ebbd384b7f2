#pragma once
// Helpers shared by the model/ I/O tests: a scratch directory and a check
// that an InputError names where the problem is.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/error.h"

namespace qcar::model::testing {

// A fresh directory under the system temp dir, removed with its contents.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "qcar-model-test-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

  // Names of everything in the directory, to catch left-over temp files.
  std::vector<std::string> Entries() const {
    std::vector<std::string> names;
    for (const auto& entry : std::filesystem::directory_iterator(path_)) {
      names.push_back(entry.path().filename().string());
    }
    return names;
  }

 private:
  std::filesystem::path path_;
};

// Runs `action`, which must throw InputError, and returns the error.
inline InputError CatchInputError(const std::function<void()>& action) {
  try {
    action();
  } catch (const InputError& error) {
    return error;
  }
  ADD_FAILURE() << "expected an InputError, none was thrown";
  return InputError("", 0, "", "(no error thrown)");
}

inline bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The error's location fields are as given and its message shows them all,
// plus `fragment` (the explanation). line 0 and field "" mean "none expected".
inline void ExpectErrorAt(const InputError& error, const std::string& file, int line,
                          const std::string& field, const std::string& fragment) {
  const std::string what = error.what();
  EXPECT_EQ(error.file(), file) << what;
  EXPECT_EQ(error.line(), line) << what;
  EXPECT_EQ(error.field(), field) << what;
  EXPECT_TRUE(Contains(what, file)) << what;
  if (line > 0) {
    // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "x" + std::string.
    std::string at_line = ":";
    at_line += std::to_string(line);
    at_line += ":";
    EXPECT_TRUE(Contains(what, at_line)) << what;
  }
  if (!field.empty()) {
    EXPECT_TRUE(Contains(what, "'" + field + "'")) << what;
  }
  EXPECT_TRUE(Contains(what, fragment)) << "missing \"" << fragment << "\" in: " << what;
}

// One bad value planted at a JSON pointer of a good document, and what the
// reader's error must name: the field and a fragment of the message.
struct JsonPatchCase {
  const char* pointer;
  nlohmann::json value;
  const char* field;
  const char* fragment;
};

// Each case on its own copy of `good`, read by `read(document, file)`: every
// one must be an InputError naming `file` and the case's field.
inline void ExpectPatchesRejected(const nlohmann::json& good, const std::vector<JsonPatchCase>& cases,
                                  const std::string& file,
                                  const std::function<void(const nlohmann::json&, const std::string&)>& read) {
  for (const JsonPatchCase& c : cases) {
    SCOPED_TRACE(c.pointer);
    nlohmann::json document = good;
    document[nlohmann::json::json_pointer(c.pointer)] = c.value;
    ExpectErrorAt(CatchInputError([&] { read(document, file); }), file, 0, c.field, c.fragment);
  }
}

}  // namespace qcar::model::testing
