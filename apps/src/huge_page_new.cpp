// The application's allocation functions: large blocks (a scan's points, normals, grids,
// kd-tree indices) on transparent huge pages.
//
// Why: a living-room register touches about 600 MB of fresh memory, 144 000 page faults in
// 4 KiB pages, about a tenth of its run on a virtual machine; a 2 MiB page takes 512 of those
// faults at once (measured: register 3.19 s -> 2.83 s). Linux gives huge pages only to ranges
// marked MADV_HUGEPAGE under Debian's default THP mode ("madvise"), and glibc's own switch
// (GLIBC_TUNABLES=glibc.malloc.hugetlb=1) is read before main, so the program marks its large
// blocks itself. Everything still comes from malloc and goes back through free, so blocks
// allocated elsewhere (libstdc++'s aligned and nothrow forms, C code) mix freely with these.
// Under AddressSanitizer the sanitizer's own allocation functions are kept.
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TLSBIM_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define TLSBIM_ASAN 1
#endif

#ifndef TLSBIM_ASAN
namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;
// Smaller blocks would leave much of their last huge page unused.
constexpr std::size_t kLargeBlock = kHugePage;

void* allocate(std::size_t size) noexcept {
  void* block = std::malloc(size == 0 ? 1 : size);
  if (block != nullptr && size >= kLargeBlock) {
    // The whole huge pages inside the block: advice only, so where the kernel has none the
    // block is ordinary memory; no page is shared with another block.
    const auto begin = (reinterpret_cast<std::uintptr_t>(block) + kHugePage - 1) & ~(kHugePage - 1);
    const auto end = (reinterpret_cast<std::uintptr_t>(block) + size) & ~(kHugePage - 1);
    if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
  }
  return block;
}

void* allocate_or_throw(std::size_t size) {
  for (;;) {
    if (void* block = allocate(size)) return block;
    const std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

}  // namespace

void* operator new(std::size_t size) { return allocate_or_throw(size); }
void* operator new[](std::size_t size) { return allocate_or_throw(size); }
// The nothrow forms as the standard has them: the throwing form's new-handler loop, caught.
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return allocate_or_throw(size);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept { return operator new(size, tag); }
void operator delete(void* block) noexcept { std::free(block); }
void operator delete[](void* block) noexcept { std::free(block); }
void operator delete(void* block, std::size_t) noexcept { std::free(block); }
void operator delete[](void* block, std::size_t) noexcept { std::free(block); }
void operator delete(void* block, const std::nothrow_t&) noexcept { std::free(block); }
void operator delete[](void* block, const std::nothrow_t&) noexcept { std::free(block); }
#endif
