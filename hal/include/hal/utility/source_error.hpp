#pragma once
// An error in a file a person wrote (a configuration, a scenario): where it is, as compilers say
// it, "FILE:LINE:COLUMN: error: MESSAGE" (CONTRACTS.md). Each loader derives its own type from it
// so that callers can tell them apart; the format is this one.
#include <cstdint>
#include <stdexcept>
#include <string>

namespace forklift::hal {

class SourceError : public std::runtime_error {
 public:
  // Line and column count from 1; 0 (unknown) is reported as 1.
  SourceError(std::string file, std::uint32_t line, std::uint32_t column,
              const std::string& message);
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] std::uint32_t line() const { return line_; }
  [[nodiscard]] std::uint32_t column() const { return column_; }

 private:
  std::string file_;
  std::uint32_t line_;
  std::uint32_t column_;
};

}  // namespace forklift::hal
