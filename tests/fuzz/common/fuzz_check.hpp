#pragma once
// What the fuzz targets share: an invariant check that fails in both builds (the libFuzzer
// binary reports the abort as a crash with the input; the replay test fails), even with NDEBUG.
#include <cstdio>
#include <cstdlib>

namespace safetrack::fuzz {

[[noreturn]] inline void invariant_failed(const char* what, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: fuzz invariant failed: %s\n", file, line, what);
  std::abort();
}

}  // namespace safetrack::fuzz

#define SAFETRACK_FUZZ_CHECK(cond) \
  ((cond) ? (void)0 : ::safetrack::fuzz::invariant_failed(#cond, __FILE__, __LINE__))
