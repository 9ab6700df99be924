#include "sim/scip_encoder.hpp"

namespace forklift::sim::scip {

char checksum(std::string_view bytes) {
  unsigned sum = 0;
  for (char c : bytes) sum += static_cast<unsigned char>(c);
  return static_cast<char>((sum & 0x3fu) + 0x30u);
}

void append_encoded(std::string& out, std::uint32_t value, int chars) {
  for (int i = chars - 1; i >= 0; --i) {
    out.push_back(static_cast<char>(((value >> (6 * i)) & 0x3fu) + 0x30u));
  }
}

void append_line(std::string& out, std::string_view content) {
  out.append(content);
  out.push_back(checksum(content));
  out.push_back('\n');
}

void append_parameter(std::string& out, std::string_view key, std::string_view value) {
  const std::size_t start = out.size();
  out.append(key);
  out.push_back(':');
  out.append(value);
  const char sum = checksum(std::string_view(out).substr(start));
  out.push_back(';');
  out.push_back(sum);
  out.push_back('\n');
}

void append_data_block(std::string& out, std::string_view encoded) {
  constexpr std::size_t kLine = 64;
  for (std::size_t i = 0; i < encoded.size(); i += kLine) {
    append_line(out, encoded.substr(i, kLine));
  }
}

}  // namespace forklift::sim::scip
