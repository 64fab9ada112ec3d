// The project's one exception type and its exit-code convention.
//
// Library code throws sensvla::Error; the CLI maps Kind::BadInput to exit
// status 2 and everything else to 1. Messages are one line and name the file,
// key or offset together with the expected and the actual value.
#pragma once

#include <stdexcept>
#include <string>

namespace sensvla {

class Error : public std::runtime_error {
 public:
  enum class Kind { BadInput, Internal };
  Error(Kind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  Kind kind() const { return kind_; }
  int exit_code() const { return kind_ == Kind::BadInput ? 2 : 1; }

 private:
  Kind kind_;
};

// A problem with data a user handed us (file contents, config, arguments).
[[noreturn]] void throw_bad_input(const std::string& message);
// A broken invariant inside the project.
[[noreturn]] void throw_internal(const std::string& message);

}  // namespace sensvla
