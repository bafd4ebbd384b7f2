#include <gtest/gtest.h>

#include "model/atomic_file.h"
#include "model/error.h"
#include "model_test_util.h"

namespace qcar::model {
namespace {

using testing::CatchInputError;
using testing::ExpectErrorAt;
using testing::ScratchDir;

TEST(ReadFile, MissingFileAndDirectory) {
  const ScratchDir dir;
  const std::string missing = dir.File("missing.csv");
  ExpectErrorAt(CatchInputError([&] { ReadFile(missing); }), missing, 0, "",
                "cannot open: No such file or directory");
  const std::string directory = dir.path().string();
  ExpectErrorAt(CatchInputError([&] { ReadFile(directory); }), directory, 0, "", "cannot read");
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(Sha256Hex(std::string("\0", 1)),
            "6e340b9cffb37a989ca544e6bb780a2c78901d3fb33738768511a30617afa01d");
}

}  // namespace
}  // namespace qcar::model
