// Invariant checks that abort with the failing expression and both operands.
//
// Use these for broken invariants (programming errors). User-facing failures
// (bad config, unknown name, unreadable file) return a dsf::Status instead.
#ifndef DSF_CORE_CHECK_H_
#define DSF_CORE_CHECK_H_

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

namespace dsf::internal {

[[noreturn]] inline void CheckFailed(const char* file, int line,
                                     const std::string& what) {
  std::fprintf(stderr, "%s:%d: check failed: %s\n", file, line, what.c_str());
  std::fflush(stderr);
  std::abort();
}

template <typename A, typename B>
std::string BinaryMessage(const char* a_expr, const char* op,
                          const char* b_expr, const A& a, const B& b) {
  std::ostringstream out;
  out << a_expr << " " << op << " " << b_expr << " (" << a << " vs " << b
      << ")";
  return out.str();
}

}  // namespace dsf::internal

#define DSF_CHECK(cond)                                          \
  do {                                                           \
    if (!(cond)) ::dsf::internal::CheckFailed(__FILE__, __LINE__, #cond); \
  } while (0)

#define DSF_CHECK_MSG(cond, msg)                                           \
  do {                                                                     \
    if (!(cond)) {                                                         \
      std::ostringstream dsf_check_out_;                                   \
      dsf_check_out_ << #cond << ": " << msg;                              \
      ::dsf::internal::CheckFailed(__FILE__, __LINE__, dsf_check_out_.str()); \
    }                                                                      \
  } while (0)

#define DSF_CHECK_OP_(a, op, b)                                            \
  do {                                                                     \
    const auto& dsf_a_ = (a);                                              \
    const auto& dsf_b_ = (b);                                              \
    if (!(dsf_a_ op dsf_b_))                                               \
      ::dsf::internal::CheckFailed(                                        \
          __FILE__, __LINE__,                                              \
          ::dsf::internal::BinaryMessage(#a, #op, #b, dsf_a_, dsf_b_));    \
  } while (0)

#define DSF_CHECK_EQ(a, b) DSF_CHECK_OP_(a, ==, b)
#define DSF_CHECK_NE(a, b) DSF_CHECK_OP_(a, !=, b)
#define DSF_CHECK_LT(a, b) DSF_CHECK_OP_(a, <, b)
#define DSF_CHECK_LE(a, b) DSF_CHECK_OP_(a, <=, b)
#define DSF_CHECK_GT(a, b) DSF_CHECK_OP_(a, >, b)
#define DSF_CHECK_GE(a, b) DSF_CHECK_OP_(a, >=, b)

#endif  // DSF_CORE_CHECK_H_
