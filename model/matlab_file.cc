#include "model/matlab_file.h"

#include <matio.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "model/atomic_file.h"
#include "model/error.h"

namespace qcar::model {
namespace {

// libmatio reports problems through a log function (by default printed to
// stderr); the last message is kept so that an error can say what it was.
thread_local std::string last_matio_message;

void KeepMatioMessage(int level, char* message) {
  if (level & (MATIO_LOG_LEVEL_ERROR | MATIO_LOG_LEVEL_CRITICAL)) last_matio_message = message ? message : "";
}

void InstallMatioLog() {
  static std::once_flag once;
  std::call_once(once, [] { Mat_LogInitFunc("qcar", KeepMatioMessage); });
}

std::string MatioDetail() {
  if (last_matio_message.empty()) return "";
  return " (libmatio: " + last_matio_message + ")";
}

struct MatCloser {
  void operator()(mat_t* mat) const { Mat_Close(mat); }
};
struct VarFreer {
  void operator()(matvar_t* var) const { Mat_VarFree(var); }
};
using MatHandle = std::unique_ptr<mat_t, MatCloser>;
using VarHandle = std::unique_ptr<matvar_t, VarFreer>;

MatHandle Open(const std::string& path) {
  InstallMatioLog();
  last_matio_message.clear();
  MatHandle mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat) {
    throw InputError(path, 0, "", "cannot read as a MATLAB .mat file (versions 4, 5 and 7.3 are read)" +
                                      MatioDetail());
  }
  return mat;
}

std::string VersionText(enum mat_ft version) {
  switch (version) {
    case MAT_FT_MAT4: return "4";
    case MAT_FT_MAT5: return "5.0";
    case MAT_FT_MAT73: return "7.3";
    default: return "unknown";
  }
}

bool IsNumericClass(enum matio_classes type) {
  return type >= MAT_C_DOUBLE && type <= MAT_C_UINT64;
}

const char* ClassName(const matvar_t& var) {
  if (var.isLogical) return "logical";
  switch (var.class_type) {
    case MAT_C_EMPTY: return "empty";
    case MAT_C_CELL: return "cell";
    case MAT_C_STRUCT: return "struct";
    case MAT_C_OBJECT: return "object";
    case MAT_C_CHAR: return "char";
    case MAT_C_SPARSE: return "sparse";
    case MAT_C_DOUBLE: return "double";
    case MAT_C_SINGLE: return "single";
    case MAT_C_INT8: return "int8";
    case MAT_C_UINT8: return "uint8";
    case MAT_C_INT16: return "int16";
    case MAT_C_UINT16: return "uint16";
    case MAT_C_INT32: return "int32";
    case MAT_C_UINT32: return "uint32";
    case MAT_C_INT64: return "int64";
    case MAT_C_UINT64: return "uint64";
    case MAT_C_FUNCTION: return "function handle";
    case MAT_C_OPAQUE: return "opaque";
  }
  return "unknown";
}

std::string Shape(const matvar_t& var) {
  std::string shape;
  for (int i = 0; i < var.rank; ++i) {
    if (i > 0) shape += 'x';  // (a "" + to_string temporary trips GCC 12's -Wrestrict false positive)
    shape += std::to_string(var.dims[i]);
  }
  return shape.empty() ? "0x0" : shape;
}

std::string Describe(const matvar_t& var) {
  return std::string("a ") + Shape(var) + (var.isComplex ? " complex " : " ") + ClassName(var) + " array";
}

// How one column of `var` is laid out in its column-major data.
struct Layout {
  std::size_t rows = 0, columns = 0;
  bool row_wise = false;  // the signals are the rows (a C x N matrix with N > C)
};

Layout LayoutOf(const matvar_t& var) {
  Layout layout{var.dims[0], var.dims[1], false};
  layout.row_wise = layout.rows > 1 && layout.columns > layout.rows;
  return layout;
}

template <typename T>
void CopyStrided(const void* data, std::size_t start, std::size_t stride, std::size_t count,
                 std::vector<double>& out) {
  const T* values = static_cast<const T*>(data);
  out.resize(count);
  for (std::size_t i = 0; i < count; ++i) out[i] = static_cast<double>(values[start + i * stride]);
}

void CopyColumn(const matvar_t& var, const MatlabColumn& column, std::vector<double>& out) {
  const Layout layout = LayoutOf(var);
  std::size_t start = 0, stride = 1;
  if (layout.rows > 1 && layout.columns > 1) {
    if (layout.row_wise) {
      start = column.column;
      stride = layout.rows;
    } else {
      start = column.column * layout.rows;
    }
  }
  const std::size_t n = column.length;
  if (n == 0 || start + (n - 1) * stride >= layout.rows * layout.columns) {
    throw InputError("", 0, column.label, "changed shape while it was read (now " + Shape(var) + ")");
  }
  switch (var.class_type) {
    case MAT_C_DOUBLE: CopyStrided<double>(var.data, start, stride, n, out); break;
    case MAT_C_SINGLE: CopyStrided<float>(var.data, start, stride, n, out); break;
    case MAT_C_INT8: CopyStrided<mat_int8_t>(var.data, start, stride, n, out); break;
    case MAT_C_UINT8: CopyStrided<mat_uint8_t>(var.data, start, stride, n, out); break;
    case MAT_C_INT16: CopyStrided<mat_int16_t>(var.data, start, stride, n, out); break;
    case MAT_C_UINT16: CopyStrided<mat_uint16_t>(var.data, start, stride, n, out); break;
    case MAT_C_INT32: CopyStrided<mat_int32_t>(var.data, start, stride, n, out); break;
    case MAT_C_UINT32: CopyStrided<mat_uint32_t>(var.data, start, stride, n, out); break;
    case MAT_C_INT64: CopyStrided<mat_int64_t>(var.data, start, stride, n, out); break;
    case MAT_C_UINT64: CopyStrided<mat_uint64_t>(var.data, start, stride, n, out); break;
    default: break;  // not offered as a column (ReadMatlabDirectory)
  }
}

}  // namespace

bool IsMatlabFile(std::string_view bytes, const std::string& path) {
  // The first 116 bytes of a version 5 or 7.3 file are descriptive text.
  const std::string_view head = bytes.substr(0, 116);
  if (head.rfind("MATLAB ", 0) == 0 && head.find("MAT-file") != std::string_view::npos) return true;
  std::string extension = std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".mat";
}

MatlabDirectory ReadMatlabDirectory(const std::string& path) {
  const MatHandle mat = Open(path);
  MatlabDirectory directory;
  directory.version = VersionText(Mat_GetVersion(mat.get()));
  for (;;) {
    VarHandle var(Mat_VarReadNextInfo(mat.get()));
    if (!var) break;
    const std::string name = var->name ? var->name : "";
    const bool numeric = (IsNumericClass(var->class_type) || var->isLogical) && !var->isComplex;
    if (!numeric || var->rank != 2) {
      directory.others.push_back({name, Describe(*var)});
      continue;
    }
    const Layout layout = LayoutOf(*var);
    if (layout.rows == 0 || layout.columns == 0) {
      directory.others.push_back({name, Describe(*var)});
    } else if (layout.rows == 1 || layout.columns == 1) {
      directory.columns.push_back({name, name, 0, layout.rows * layout.columns});
    } else if (layout.row_wise) {
      for (std::size_t r = 0; r < layout.rows; ++r) {
        directory.columns.push_back({name + "(" + std::to_string(r + 1) + ",:)", name, r, layout.columns});
      }
    } else {
      for (std::size_t c = 0; c < layout.columns; ++c) {
        directory.columns.push_back({name + "(:," + std::to_string(c + 1) + ")", name, c, layout.rows});
      }
    }
  }
  if (!last_matio_message.empty() && directory.columns.empty() && directory.others.empty()) {
    throw InputError(path, 0, "", "cannot list the variables of this .mat file" + MatioDetail());
  }
  return directory;
}

std::vector<std::vector<double>> ReadMatlabColumns(const std::string& path, const std::vector<MatlabColumn>& columns,
                                                   std::uint64_t max_bytes) {
  const MatHandle mat = Open(path);
  std::map<std::string, VarHandle> variables;
  std::uint64_t decoded = 0;
  for (const MatlabColumn& column : columns) {
    if (variables.count(column.variable)) continue;
    VarHandle info(Mat_VarReadInfo(mat.get(), column.variable.c_str()));
    if (!info) {
      throw InputError(path, 0, column.variable, "cannot read the variable" + MatioDetail());
    }
    std::uint64_t elements = 1;
    for (int i = 0; i < info->rank; ++i) elements *= info->dims[i];
    decoded += elements * Mat_SizeOfClass(info->class_type);
    if (decoded > max_bytes) {
      throw InputError(path, 0, column.variable,
                       "the variables read hold " + FormatByteSize(decoded) + " decoded, more than the cap of " +
                           FormatByteSize(max_bytes) + " (raise it with --max-input-size)");
    }
    VarHandle var(Mat_VarRead(mat.get(), column.variable.c_str()));
    if (!var || var->data == nullptr) {
      throw InputError(path, 0, column.variable, "cannot read the variable's data" + MatioDetail());
    }
    variables.emplace(column.variable, std::move(var));
  }
  std::vector<std::vector<double>> values(columns.size());
  for (std::size_t i = 0; i < columns.size(); ++i) {
    CopyColumn(*variables.at(columns[i].variable), columns[i], values[i]);
  }
  return values;
}

}  // namespace qcar::model
