// Errors as values at module boundaries: a Result<T> holds either a value or a one-line
// message that names what is wrong and where (file, line, option).
//
//   Result<Mesh> m = read_obj(path);
//   if (!m) return m;                  // a failed Status or Result<U> passes up as is
//   use(*m);
#pragma once

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>

namespace facesculpt {

// What failed: the request itself (the default), or the device that ran it (lost, out of
// memory), which leaves the request valid: a caller may run it again elsewhere, e.g. on the CPU.
enum class ErrorKind { kRequest, kDevice };

struct Error {
  std::string message;
  ErrorKind kind = ErrorKind::kRequest;
};

// For operations that return nothing but may fail.
struct Ok {};

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}                                 // NOLINT: implicit by design
  Result(Error error) : error_(std::move(error.message)), kind_(error.kind) {}  // NOLINT
  // A failed Result of another type (a Status, say) passes its error up without re-wrapping:
  // `if (!st) return st;` in a function returning Result<T>. Converting a success is a bug.
  template <class U>
  requires(!std::is_same_v<U, T>) Result(const Result<U>& other)
      : error_(other.error()), kind_(other.kind()) {  // NOLINT
    if (other.ok()) die("a successful Result converted to another type");
  }

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  // The value; reading it from an error is a bug, reported with the error before aborting.
  T& value() & { return checked(); }
  const T& value() const& { return checked(); }
  T&& value() && { return std::move(checked()); }
  T& operator*() & { return checked(); }
  const T& operator*() const& { return checked(); }
  T&& operator*() && { return std::move(checked()); }
  T* operator->() { return &checked(); }
  const T* operator->() const { return &checked(); }
  const std::string& error() const { return error_; }
  ErrorKind kind() const { return kind_; }
  // The error with `prefix` before its message, of the same kind: `return r.error_with(op + ": ");`.
  Error error_with(const std::string& prefix) const { return Error{prefix + error_, kind_}; }

 private:
  [[noreturn]] static void die(const std::string& why) {
    std::fprintf(stderr, "facesculpt: %s\n", why.c_str());
    std::abort();
  }
  T& checked() {
    if (!value_) die("value() of a failed Result: " + error_);
    return *value_;
  }
  const T& checked() const {
    if (!value_) die("value() of a failed Result: " + error_);
    return *value_;
  }

  std::optional<T> value_;
  std::string error_;
  ErrorKind kind_ = ErrorKind::kRequest;
};

using Status = Result<Ok>;

inline Error fail(std::string message) { return Error{std::move(message)}; }

}  // namespace facesculpt
