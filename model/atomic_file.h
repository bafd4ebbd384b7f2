#pragma once
// Output is never half-written: files are written to a temporary name in the
// same directory and renamed over the target, which POSIX makes atomic.

#include <string>

namespace qcar::model {

// Writes `content` to `path` atomically. Throws InputError (naming the path)
// when the directory is not writable or the write fails.
void WriteFileAtomically(const std::string& path, const std::string& content);

// Reads a whole file; throws InputError naming the path if it cannot.
std::string ReadFile(const std::string& path);

// Lower-case hex SHA-256 of a byte string (for provenance records).
std::string Sha256Hex(const std::string& bytes);

}  // namespace qcar::model
