// The counting allocation functions of allocation_counter.h. Replacing malloc by ELF symbol
// interposition is supported by glibc ("Replacing malloc" in its manual); forwarding to the
// __libc_* entry points keeps glibc's allocator, so memory from either side may be freed by
// the other and free, malloc_usable_size and the rest need no replacement.
#include "allocation_counter.h"

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define RECAP_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define RECAP_COUNT_MALLOC 0
#endif
#endif
#ifndef RECAP_COUNT_MALLOC
#define RECAP_COUNT_MALLOC 1
#endif

namespace {
// Constant-initialised: valid before any constructor runs (the loader and libstdc++ allocate
// early).
constinit std::atomic<long> g_allocations{0};
constinit std::atomic<long> g_news{0};

void Count() { g_allocations.fetch_add(1, std::memory_order_relaxed); }
}  // namespace

namespace recap::test_support {
long AllocationsSoFar() { return g_allocations.load(std::memory_order_relaxed); }
long NewsSoFar() { return g_news.load(std::memory_order_relaxed); }
bool CountsMalloc() { return RECAP_COUNT_MALLOC != 0; }
}  // namespace recap::test_support

// operator new counts itself; its malloc is counted as well where malloc is replaced, so an
// allocation counts once in AllocationsSoFar() either way.
namespace {
void* CountedNew(std::size_t size) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (!RECAP_COUNT_MALLOC) Count();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) { return CountedNew(size); }
void* operator new[](std::size_t size) { return CountedNew(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#if RECAP_COUNT_MALLOC
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);

void* malloc(std::size_t size) noexcept {
  Count();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  Count();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  Count();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  Count();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  Count();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  const bool power_of_two = alignment != 0 && (alignment & (alignment - 1)) == 0;
  if (!power_of_two || alignment % sizeof(void*) != 0) return EINVAL;
  Count();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"

#endif  // RECAP_COUNT_MALLOC
