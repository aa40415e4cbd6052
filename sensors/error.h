// The two tiers of errors.
//  * InputError: bad input from a user (scene file, mesh, command line). It carries the file,
//    the key path (or line) and the reason; the app prints one line and exits with status 2.
//  * FLASHCOV_CHECK: a programmer error, always on, printing both operands.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace flashcov {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string key, std::string reason)
      : std::runtime_error(Format(file, key, reason)),
        file_(std::move(file)),
        key_(std::move(key)),
        reason_(std::move(reason)) {}

  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  const std::string& reason() const { return reason_; }

 private:
  static std::string Format(const std::string& file, const std::string& key,
                            const std::string& reason) {
    std::string s = file.empty() ? std::string("<input>") : file;
    if (!key.empty()) s += ": " + key;
    return s + ": " + reason;
  }
  std::string file_, key_, reason_;
};

// An internal invariant failed: a bug in flashcov, not in the input (exit status 1).
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

// Error messages quote at most this many characters of an offending value: a 100 MB scalar or
// a binary token is not echoed whole.
inline constexpr std::size_t kMaxQuotedChars = 40;

// A value for a message: printable ASCII (anything else as '?'), at most `max_chars`
// characters, then "..." where it was longer.
inline std::string PrintableValue(std::string_view text, std::size_t max_chars = kMaxQuotedChars) {
  std::string s;
  for (std::size_t i = 0; i < text.size() && i < max_chars; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    s += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (text.size() > max_chars) s += "...";
  return s;
}

namespace detail {
template <class A, class B>
[[noreturn]] void CheckFailed(const char* expr, const A& a, const B& b, const char* file,
                              int line) {
  std::ostringstream os;
  os << file << ":" << line << ": check failed: " << expr << " (" << a << " vs " << b << ")";
  throw InternalError(os.str());
}
}  // namespace detail

}  // namespace flashcov

#define FLASHCOV_CHECK_OP(a, op, b)                                                          \
  do {                                                                                       \
    const auto& flashcov_a_ = (a);                                                           \
    const auto& flashcov_b_ = (b);                                                           \
    if (!(flashcov_a_ op flashcov_b_))                                                       \
      ::flashcov::detail::CheckFailed(#a " " #op " " #b, flashcov_a_, flashcov_b_, __FILE__, \
                                      __LINE__);                                             \
  } while (0)
#define FLASHCOV_CHECK_EQ(a, b) FLASHCOV_CHECK_OP(a, ==, b)
#define FLASHCOV_CHECK_LT(a, b) FLASHCOV_CHECK_OP(a, <, b)
#define FLASHCOV_CHECK_LE(a, b) FLASHCOV_CHECK_OP(a, <=, b)
#define FLASHCOV_CHECK(cond) FLASHCOV_CHECK_OP(static_cast<bool>(cond), ==, true)
