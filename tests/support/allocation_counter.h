// Counting the heap allocations of a test binary (Drake's limit-malloc test in miniature).
// A test executable that links the object library recap_test_allocation_counter
// (tests/CMakeLists.txt) has every allocation of the process counted:
//   - glibc's malloc, calloc, realloc, aligned_alloc, posix_memalign and memalign are replaced
//     by versions that count and forward to glibc's own (__libc_malloc ...). Eigen allocates
//     with std::malloc, not operator new, so only this sees its temporaries, and the C
//     libraries' allocations (SUNDIALS);
//   - the global operator new and new[] are replaced too and counted apart (NewSince()): the
//     C++ code's own allocations. In sanitizer builds, whose runtime owns malloc, only these
//     are counted (CountsMalloc() false), and Since() counts them.
//
//   const test_support::AllocationCount count;
//   HotPath();
//   EXPECT_EQ(count.Since(), 0);
//
// Pitfalls: the replacement is process-wide, so give such a test a binary of its own and do
// not define another operator new in it (the link fails with a duplicate symbol); a failing
// gtest assertion allocates its message, so keep assertions that may fail outside the span
// being counted or accept that the count then includes them (the test fails anyway).
#pragma once

namespace recap::test_support {

// Allocations counted in this process since it started: every heap allocation (one for each
// operator new too), or operator new's alone where CountsMalloc() is false.
long AllocationsSoFar();
// The global operator new and new[] calls in this process since it started.
long NewsSoFar();

// True where malloc and its relatives are counted; false in sanitizer builds (operator new
// and new[] only).
bool CountsMalloc();

// The allocations made since construction.
class AllocationCount {
 public:
  AllocationCount() : start_(AllocationsSoFar()), news_start_(NewsSoFar()) {}
  long Since() const { return AllocationsSoFar() - start_; }
  long NewSince() const { return NewsSoFar() - news_start_; }

 private:
  long start_;
  long news_start_;
};

}  // namespace recap::test_support
