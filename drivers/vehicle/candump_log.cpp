#include "vehicle/candump_log.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "vehicle/codec.hpp"

namespace forklift::vehicle {

namespace {

bool parse_hex(std::string_view text, std::uint32_t& out) {
  if (text.empty()) return false;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), out, 16);
  return ec == std::errc() && ptr == text.data() + text.size();
}

std::optional<hal::CanFrame> frame_from(std::string_view id_text,
                                        const std::vector<std::string_view>& bytes) {
  hal::CanFrame frame;
  if (!parse_hex(id_text, frame.id) || bytes.size() > 8) return std::nullopt;
  frame.extended = id_text.size() > 3;
  // candump writes 3 digits for an 11-bit id and 8 for a 29-bit one; more than the id can hold is
  // not a frame (a fuzzer found "24691356#..." accepted as a 32-bit id).
  if (frame.id > (frame.extended ? 0x1FFFFFFFU : 0x7FFU)) return std::nullopt;
  frame.len = static_cast<std::uint8_t>(bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::uint32_t value = 0;
    if (bytes[i].size() != 2 || !parse_hex(bytes[i], value)) return std::nullopt;
    frame.data[i] = static_cast<std::uint8_t>(value);
  }
  return frame;
}

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

}  // namespace

std::optional<hal::CanFrame> parse_candump_line(std::string_view line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  const std::vector<std::string_view> w = words(line);
  if (w.size() == 3 && w[0].size() >= 3 && w[0].front() == '(' &&
      w[0].back() == ')') {  // -L: (stamp) iface ID#DATA
    const std::size_t hash = w[2].find('#');
    if (hash == std::string_view::npos) return std::nullopt;
    const std::string_view data = w[2].substr(hash + 1);
    if (data.size() % 2 != 0 || data.find('R') != std::string_view::npos) return std::nullopt;
    std::vector<std::string_view> bytes;
    for (std::size_t i = 0; i < data.size(); i += 2) bytes.push_back(data.substr(i, 2));
    auto frame = frame_from(w[2].substr(0, hash), bytes);
    if (frame) {
      // The capture time: a finite number of seconds, all of what is between the parentheses.
      const std::string stamp(w[0].substr(1, w[0].size() - 2));
      char* end = nullptr;
      frame->stamp_s = std::strtod(stamp.c_str(), &end);
      if (end != stamp.c_str() + stamp.size() || !std::isfinite(frame->stamp_s)) {
        return std::nullopt;
      }
    }
    return frame;
  }
  if (w.size() >= 3 && w[2].size() >= 3 && w[2].front() == '[' && w[2].back() == ']') {
    std::vector<std::string_view> bytes(w.begin() + 3, w.end());
    std::uint32_t dlc = 0;
    if (!parse_hex(w[2].substr(1, w[2].size() - 2), dlc) || dlc != bytes.size())
      return std::nullopt;
    return frame_from(w[1], bytes);
  }
  return std::nullopt;
}

bool StreamCheck::clean() const {
  for (const auto& [id, check] : by_id) {
    if (check.bad_crc != 0 || check.repeated_counter != 0 || check.counter_jumps != 0) return false;
  }
  return true;
}

void StreamChecker::add(const hal::CanFrame& frame) {
  if (frame.extended || find_message(frame.id) == nullptr) {
    ++result_.foreign_frames;
    return;
  }
  IdCheck& check = result_.by_id[frame.id];
  ++check.frames;
  auto decoded = decode(frame);
  if (!decoded.ok()) {
    ++check.bad_crc;
    return;
  }
  const std::uint8_t counter = message_counter(*decoded);
  auto last = last_counter_.find(frame.id);
  if (last != last_counter_.end()) {
    const unsigned step = (counter - last->second) & 0x0FU;
    if (step == 0) {
      ++check.repeated_counter;
    } else if (step != 1) {
      check.counter_jumps += step - 1;
    }
  }
  last_counter_[frame.id] = counter;
}

}  // namespace forklift::vehicle
