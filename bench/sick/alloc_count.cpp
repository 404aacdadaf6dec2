#include "alloc_count.hpp"

#include <cstdlib>
#include <new>

namespace {
thread_local bool g_on = false;
thread_local std::uint64_t g_count = 0;
}  // namespace

namespace bench {
void count_allocations(bool on) {
  g_on = on;
}
std::uint64_t allocations() {
  return g_count;
}
}  // namespace bench

void* operator new(std::size_t n) {
  if (g_on) ++g_count;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (g_on) ++g_count;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
