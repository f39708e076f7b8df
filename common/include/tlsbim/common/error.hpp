// Errors as values: a std::error_code with a domain category plus the sentence an operator
// reads (which file, field or frame, and why). Exceptions are used only at the CLI boundary.
#pragma once

#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <utility>
#include <variant>

namespace tlsbim {

enum class Errc {
  invalid_argument = 1,  // a caller passed something the function cannot use
  io_error,              // the OS refused a read or write
  parse_error,           // a file's syntax is broken
  invalid_data,          // a file parsed but its content breaks a rule
  not_found,             // a named thing (file, scene, station) does not exist
};

const std::error_category& common_category() noexcept;
std::error_code make_error_code(Errc e) noexcept;

struct Error {
  std::error_code code;
  std::string message;  // complete, human-readable; names the file/field/frame and the reason
};

// Text taken from a file, made fit for a one-line message: printable ASCII is kept, a line
// break becomes "; ", anything else '?', and it is cut at `max` characters ("...").
std::string printable(std::string_view text, std::size_t max = 60);

inline Error make_error(Errc e, std::string message) { return {make_error_code(e), std::move(message)}; }

// Result<T>: a T or an Error. Minimal std::expected stand-in for C++20.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Result(Error error) : state_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const noexcept { return state_.index() == 0; }
  explicit operator bool() const noexcept { return ok(); }

  T& value() & { return std::get<0>(state_); }
  const T& value() const& { return std::get<0>(state_); }
  T&& value() && { return std::get<0>(std::move(state_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const Error& error() const& { return std::get<1>(state_); }
  Error&& error() && { return std::get<1>(std::move(state_)); }

 private:
  std::variant<T, Error> state_;
};

// Status: success or an Error.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)), failed_(true) {}  // NOLINT(google-explicit-constructor)
  bool ok() const noexcept { return !failed_; }
  explicit operator bool() const noexcept { return ok(); }
  const Error& error() const { return error_; }

 private:
  Error error_{};
  bool failed_ = false;
};

}  // namespace tlsbim

template <>
struct std::is_error_code_enum<tlsbim::Errc> : std::true_type {};
