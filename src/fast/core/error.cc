#include "fast/core/error.h"

namespace fast::core {

void CheckFailed(const char* expr, const char* file, int line, const char* msg) {
  std::fprintf(stderr, "FAST_CHECK failed at %s:%d: %s (%s)\n", file, line, msg, expr);
  std::abort();
}

}  // namespace fast::core
