#include "core/alloc_counter.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace forklift::core::alloc_counter {
namespace {

// constinit: plain static TLS with no initialisation guard, so reading it from inside operator new
// can never recurse into an allocation.
constinit thread_local bool t_counting = false;
constinit thread_local std::uint64_t t_count = 0;
std::atomic<std::uint64_t> g_count{0};

void note_allocation() noexcept {
  if (t_counting) {
    ++t_count;
    g_count.fetch_add(1, std::memory_order_relaxed);
  }
}

void* allocate(std::size_t size) {
  note_allocation();
  if (size == 0) size = 1;  // operator new must return a distinct non-null pointer
  for (;;) {
    if (void* p = std::malloc(size)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void* allocate_aligned(std::size_t size, std::align_val_t align) {
  note_allocation();
  const auto alignment = static_cast<std::size_t>(align);
  // aligned_alloc wants a size that is a multiple of the alignment (and alignment >= void*).
  const std::size_t a = alignment < sizeof(void*) ? sizeof(void*) : alignment;
  std::size_t rounded = size == 0 ? a : (size + a - 1) / a * a;
  if (rounded < size) throw std::bad_alloc();  // overflow
  for (;;) {
    if (void* p = std::aligned_alloc(a, rounded)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

}  // namespace

void set_counting(bool on) noexcept {
  t_counting = on;
}
bool counting() noexcept {
  return t_counting;
}
std::uint64_t count() noexcept {
  return g_count.load(std::memory_order_relaxed);
}
std::uint64_t thread_count() noexcept {
  return t_count;
}

}  // namespace forklift::core::alloc_counter

namespace ac = forklift::core::alloc_counter;

void* operator new(std::size_t size) {
  return ac::allocate(size);
}
void* operator new[](std::size_t size) {
  return ac::allocate(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return ac::allocate(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return ac::allocate(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t align) {
  return ac::allocate_aligned(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return ac::allocate_aligned(size, align);
}
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  try {
    return ac::allocate_aligned(size, align);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  try {
    return ac::allocate_aligned(size, align);
  } catch (...) {
    return nullptr;
  }
}

void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  std::free(p);
}
