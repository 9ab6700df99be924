#pragma once
// A reader for the subset of DBC the project uses: BU_, BO_, SG_ (Intel or Motorola, signed or
// not, plain or multiplexed), CM_, VAL_ and BA_ "GenMsgCycleTime". Everything else (VERSION, NS_,
// BS_, BA_DEF_, ...) is skipped. For tools and tests: it allocates freely.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hal/result.hpp"

namespace forklift::vehicle {

struct DbcSignal {
  std::string name;
  std::string multiplex;  // "", "M" (the multiplexer) or "mN"
  std::uint32_t start_bit = 0;
  std::uint32_t length = 0;
  bool little_endian = true;  // @1 = Intel, @0 = Motorola
  bool is_signed = false;
  double scale = 1.0;
  double offset = 0.0;
  double min = 0.0;
  double max = 0.0;
  std::string unit;
  std::vector<std::string> receivers;
  std::vector<std::pair<std::int64_t, std::string>> values;  // VAL_, in file order
  std::string comment;
};

struct DbcMessage {
  std::uint32_t id = 0;  // without the extended flag bit
  bool extended = false;
  std::string name;
  std::uint32_t length = 0;
  std::string sender;
  std::vector<DbcSignal> signals;
  std::optional<std::uint32_t> cycle_ms;  // BA_ "GenMsgCycleTime"
  std::string comment;

  [[nodiscard]] const DbcSignal* find_signal(std::string_view signal_name) const;
};

struct DbcFile {
  std::vector<std::string> nodes;  // BU_
  std::vector<DbcMessage> messages;
  std::string comment;  // the file's CM_ "..."

  [[nodiscard]] const DbcMessage* find_message(std::uint32_t id) const;
};

// Where a parse failed, for a readable message: "forklift.dbc:42: SG_ outside a BO_".
struct DbcDiagnostic {
  int line = 0;
  std::string message;
};

Result<DbcFile> parse_dbc(std::string_view text, DbcDiagnostic* diagnostic = nullptr);
Result<DbcFile> load_dbc(const std::string& path, DbcDiagnostic* diagnostic = nullptr);

// The DBC's own reading of a signal in a classic CAN payload, bit by bit (Intel only: Motorola
// signals give kNotSupported). Raw values are sign-extended for signed signals.
Result<std::int64_t> dbc_extract_raw(const DbcSignal& signal, std::span<const std::uint8_t> data);
Result<void> dbc_insert_raw(const DbcSignal& signal, std::int64_t raw,
                            std::span<std::uint8_t> data);
inline double dbc_physical(const DbcSignal& signal, std::int64_t raw) {
  return static_cast<double>(raw) * signal.scale + signal.offset;
}

}  // namespace forklift::vehicle
