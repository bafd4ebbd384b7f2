#pragma once
// MATLAB .mat files, as most measured data sets in this field ship: read
// through libmatio (Debian's libmatio-dev, built with HDF5), so version 4,
// version 5 (compressed or not) and version 7.3 (HDF5) files are all read
// by one well-tested library rather than a hand-written parser.
//
// A .mat file is a set of named arrays. qcar reads numeric ones as columns of
// a table (model/table.h): a vector (N x 1 or 1 x N, also 1 x 1) is one
// column named after its variable; an N x K matrix (K > 1) gives K columns
// named "NAME(:,1)" ... "NAME(:,K)", so one column of a recorded matrix is
// chosen as `--x 'x_F(:,2)'`. Every other variable (text, cells, structs,
// sparse or complex arrays, arrays of 3 or more dimensions) is listed for
// messages but cannot be selected.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace qcar::model {

// One column a .mat file offers.
struct MatlabColumn {
  std::string label;     // "qm", or "x_F(:,2)" for a matrix column
  std::string variable;  // "x_F"
  std::size_t column = 0;  // 0-based column of the variable (0 for a vector)
  std::size_t length = 0;  // elements
};

// A variable that is not a column, with why ("a 1x32 char array").
struct MatlabOther {
  std::string variable;
  std::string what;
};

struct MatlabDirectory {
  std::string version;  // "4", "5.0" or "7.3"
  std::vector<MatlabColumn> columns;
  std::vector<MatlabOther> others;
};

// Whether bytes are a .mat file: a version 5 or 7.3 file starts with the text
// "MATLAB 5.0 MAT-file" / "MATLAB 7.3 MAT-file"; a version 4 file has no
// text header, so it is recognised by the ".mat" extension of `path`.
bool IsMatlabFile(std::string_view bytes, const std::string& path);

// Lists the variables of a .mat file, reading no data. Throws InputError
// naming the file when libmatio cannot open it.
MatlabDirectory ReadMatlabDirectory(const std::string& path);

// The values of the given columns, as doubles (any numeric class; logical
// as 0/1). Each variable is read once. `max_bytes` caps the decoded size of
// the variables read (a compressed variable can inflate far beyond the
// file's size). Throws InputError naming the file and the variable.
std::vector<std::vector<double>> ReadMatlabColumns(const std::string& path,
                                                   const std::vector<MatlabColumn>& columns,
                                                   std::uint64_t max_bytes);

}  // namespace qcar::model
