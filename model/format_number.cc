#include "model/format_number.h"

#include <cstdio>

namespace qcar::model {

std::string FormatNumber(double value, int significant) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", significant, value);
  return buffer;
}

}  // namespace qcar::model
