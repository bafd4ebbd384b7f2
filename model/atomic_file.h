#pragma once
// Reading whole input files, and hashing them for provenance. Writing is in
// model/output_file.h.

#include <string>

namespace qcar::model {

// Reads a whole file; throws InputError naming the path if it cannot.
std::string ReadFile(const std::string& path);

// Lower-case hex SHA-256 of a byte string (for provenance records).
std::string Sha256Hex(const std::string& bytes);

}  // namespace qcar::model
