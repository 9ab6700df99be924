#include "vehicle/dbc_file.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <sstream>

namespace forklift::vehicle {

const DbcSignal* DbcMessage::find_signal(std::string_view signal_name) const {
  const auto it = std::find_if(signals.begin(), signals.end(),
                               [signal_name](const DbcSignal& s) { return s.name == signal_name; });
  return it == signals.end() ? nullptr : &*it;
}

const DbcMessage* DbcFile::find_message(std::uint32_t id) const {
  const auto it = std::find_if(messages.begin(), messages.end(),
                               [id](const DbcMessage& m) { return m.id == id; });
  return it == messages.end() ? nullptr : &*it;
}

namespace {

constexpr std::uint32_t kExtendedFlag = 0x80000000U;
constexpr char kSyntaxText[] = "dbc: syntax error";

// A cursor over one statement (which may span lines when a string does).
class Cursor {
 public:
  explicit Cursor(std::string_view text) : text_(text) {}

  void skip_space() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_])) != 0) {
      ++pos_;
    }
  }
  [[nodiscard]] bool at_end() {
    skip_space();
    return pos_ >= text_.size();
  }
  [[nodiscard]] char peek() {
    skip_space();
    return pos_ < text_.size() ? text_[pos_] : '\0';
  }
  bool accept(char c) {
    if (peek() == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool accept_word(std::string_view word) {
    skip_space();
    if (text_.substr(pos_, word.size()) == word) {
      const std::size_t end = pos_ + word.size();
      if (end == text_.size() || !is_word_char(text_[end])) {
        pos_ = end;
        return true;
      }
    }
    return false;
  }
  std::optional<std::string> word() {
    skip_space();
    const std::size_t begin = pos_;
    while (pos_ < text_.size() && is_word_char(text_[pos_])) {
      ++pos_;
    }
    if (pos_ == begin) {
      return std::nullopt;
    }
    return std::string(text_.substr(begin, pos_ - begin));
  }
  std::optional<std::string> quoted() {
    if (!accept('"')) {
      return std::nullopt;
    }
    std::string out;
    while (pos_ < text_.size()) {
      const char c = text_[pos_++];
      if (c == '\\' && pos_ < text_.size()) {
        out += text_[pos_++];
      } else if (c == '"') {
        return out;
      } else {
        out += c;
      }
    }
    return std::nullopt;
  }
  std::optional<double> number() {
    skip_space();
    const std::size_t begin = pos_;
    while (pos_ < text_.size() &&
           (std::isdigit(static_cast<unsigned char>(text_[pos_])) != 0 ||
            std::string_view("+-.eE").find(text_[pos_]) != std::string_view::npos)) {
      ++pos_;
    }
    double value = 0.0;
    const char* first = text_.data() + begin;
    const char* last = text_.data() + pos_;
    if (begin < pos_ && *first == '+') {
      ++first;
    }
    const auto [ptr, ec] = std::from_chars(first, last, value);
    if (begin == pos_ || ec != std::errc{} || ptr != last) {
      return std::nullopt;
    }
    return value;
  }
  std::optional<std::int64_t> integer() {
    const std::optional<double> value = number();
    if (!value || *value != static_cast<double>(static_cast<std::int64_t>(*value))) {
      return std::nullopt;
    }
    return static_cast<std::int64_t>(*value);
  }
  // One character, no space skipping (the sign right after the byte-order digit).
  char take() { return pos_ < text_.size() ? text_[pos_++] : '\0'; }

 private:
  static bool is_word_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
  }
  std::string_view text_;
  std::size_t pos_ = 0;
};

DbcSignal* find_signal(DbcMessage* m, const std::optional<std::string>& name) {
  if (m == nullptr || !name) {
    return nullptr;
  }
  for (DbcSignal& s : m->signals) {
    if (s.name == *name) {
      return &s;
    }
  }
  return nullptr;
}

class Parser {
 public:
  Parser(DbcFile& file, DbcDiagnostic* diagnostic) : file_(file), diagnostic_(diagnostic) {}

  bool fail(int line, std::string message) {
    if (diagnostic_ != nullptr) {
      diagnostic_->line = line;
      diagnostic_->message = std::move(message);
    }
    return false;
  }

  bool statement(std::string_view text, int line) {
    Cursor c(text);
    if (c.accept_word("BO_")) {
      return message(c, line);
    }
    if (c.accept_word("SG_")) {
      return signal(c, line);
    }
    if (c.accept_word("BU_")) {
      c.accept(':');
      while (std::optional<std::string> node = c.word()) {
        file_.nodes.push_back(std::move(*node));
      }
      return true;
    }
    if (c.accept_word("CM_")) {
      return comment(c, line);
    }
    if (c.accept_word("VAL_")) {
      return values(c, line);
    }
    if (c.accept_word("BA_")) {
      return attribute(c, line);
    }
    return true;  // outside the subset: VERSION, NS_, BS_, BA_DEF_, VAL_TABLE_, ...
  }

 private:
  DbcMessage* message_by_raw_id(std::int64_t raw_id) {
    const auto id = static_cast<std::uint32_t>(raw_id) & ~kExtendedFlag;
    for (DbcMessage& m : file_.messages) {
      if (m.id == id) {
        return &m;
      }
    }
    return nullptr;
  }

  bool message(Cursor& c, int line) {
    DbcMessage m;
    const std::optional<std::int64_t> id = c.integer();
    std::optional<std::string> name = c.word();
    if (!id || *id < 0 || !name || !c.accept(':')) {
      return fail(line, "BO_: expected 'BO_ ID NAME: LENGTH SENDER'");
    }
    const std::optional<std::int64_t> length = c.integer();
    std::optional<std::string> sender = c.word();
    if (!length || *length < 0 || *length > 64 || !sender) {
      return fail(line, "BO_ " + *name + ": expected the length and the sender");
    }
    m.extended = (static_cast<std::uint64_t>(*id) & kExtendedFlag) != 0;
    m.id = static_cast<std::uint32_t>(*id) & ~kExtendedFlag;
    m.name = std::move(*name);
    m.length = static_cast<std::uint32_t>(*length);
    m.sender = std::move(*sender);
    file_.messages.push_back(std::move(m));
    return true;
  }

  bool signal(Cursor& c, int line) {
    if (file_.messages.empty()) {
      return fail(line, "SG_ outside a BO_");
    }
    DbcSignal s;
    std::optional<std::string> name = c.word();
    if (!name) {
      return fail(line, "SG_: expected a signal name");
    }
    s.name = std::move(*name);
    if (c.peek() != ':') {
      std::optional<std::string> mux = c.word();
      if (!mux) {
        return fail(line, "SG_ " + s.name + ": expected ':'");
      }
      s.multiplex = std::move(*mux);
    }
    const std::string where = "SG_ " + s.name + ": ";
    if (!c.accept(':')) {
      return fail(line, where + "expected ':'");
    }
    const std::optional<std::int64_t> start = c.integer();
    if (!start || *start < 0 || !c.accept('|')) {
      return fail(line, where + "expected START|LENGTH");
    }
    // LENGTH@O S: parse the length and the byte-order digit by hand, the sign follows directly.
    const std::optional<std::int64_t> length = c.integer();
    if (!length || *length <= 0 || *length > 64 || !c.accept('@')) {
      return fail(line, where + "expected LENGTH@ORDER");
    }
    const char order = c.take();
    const char sign = c.take();
    if ((order != '0' && order != '1') || (sign != '+' && sign != '-')) {
      return fail(line, where + "byte order must be 0 or 1 and the sign + or -");
    }
    s.start_bit = static_cast<std::uint32_t>(*start);
    s.length = static_cast<std::uint32_t>(*length);
    s.little_endian = order == '1';
    s.is_signed = sign == '-';
    std::optional<double> scale;
    std::optional<double> offset;
    if (!c.accept('(') || !(scale = c.number()) || !c.accept(',') || !(offset = c.number()) ||
        !c.accept(')')) {
      return fail(line, where + "expected (SCALE,OFFSET)");
    }
    std::optional<double> min;
    std::optional<double> max;
    if (!c.accept('[') || !(min = c.number()) || !c.accept('|') || !(max = c.number()) ||
        !c.accept(']')) {
      return fail(line, where + "expected [MIN|MAX]");
    }
    std::optional<std::string> unit = c.quoted();
    if (!unit) {
      return fail(line, where + "expected \"UNIT\"");
    }
    s.scale = *scale;
    s.offset = *offset;
    s.min = *min;
    s.max = *max;
    s.unit = std::move(*unit);
    do {
      std::optional<std::string> receiver = c.word();
      if (!receiver) {
        return fail(line, where + "expected receivers");
      }
      s.receivers.push_back(std::move(*receiver));
    } while (c.accept(','));
    if (!c.at_end()) {
      return fail(line, where + "unexpected text after the receivers");
    }
    DbcMessage& m = file_.messages.back();
    if (m.find_signal(s.name) != nullptr) {
      return fail(line, where + "defined twice in " + m.name);
    }
    m.signals.push_back(std::move(s));
    return true;
  }

  bool comment(Cursor& c, int line) {
    if (c.accept_word("BO_")) {
      const std::optional<std::int64_t> id = c.integer();
      DbcMessage* m = id ? message_by_raw_id(*id) : nullptr;
      std::optional<std::string> text = c.quoted();
      if (m == nullptr || !text) {
        return fail(line, "CM_ BO_: unknown message or missing text");
      }
      m->comment = std::move(*text);
      return true;
    }
    if (c.accept_word("SG_")) {
      const std::optional<std::int64_t> id = c.integer();
      DbcMessage* m = id ? message_by_raw_id(*id) : nullptr;
      const std::optional<std::string> name = c.word();
      DbcSignal* s = find_signal(m, name);
      std::optional<std::string> text = c.quoted();
      if (s == nullptr || !text) {
        return fail(line, "CM_ SG_: unknown message or signal, or missing text");
      }
      s->comment = std::move(*text);
      return true;
    }
    if (c.peek() == '"') {
      std::optional<std::string> text = c.quoted();
      if (!text) {
        return fail(line, "CM_: unterminated string");
      }
      file_.comment = std::move(*text);
    }
    return true;  // CM_ BU_ / CM_ EV_: not kept
  }

  bool values(Cursor& c, int line) {
    const std::optional<std::int64_t> id = c.integer();
    DbcMessage* m = id ? message_by_raw_id(*id) : nullptr;
    const std::optional<std::string> name = c.word();
    DbcSignal* s = find_signal(m, name);
    if (s == nullptr) {
      return fail(line, "VAL_: unknown message or signal");
    }
    while (!c.accept(';')) {
      const std::optional<std::int64_t> raw = c.integer();
      std::optional<std::string> text = c.quoted();
      if (!raw || !text) {
        return fail(line, "VAL_ " + s->name + ": expected RAW \"TEXT\" pairs and ';'");
      }
      s->values.emplace_back(*raw, std::move(*text));
    }
    return true;
  }

  bool attribute(Cursor& c, int line) {
    const std::optional<std::string> name = c.quoted();
    if (!name) {
      return fail(line, "BA_: expected an attribute name");
    }
    if (*name != "GenMsgCycleTime") {
      return true;
    }
    if (!c.accept_word("BO_")) {
      return fail(line, "BA_ GenMsgCycleTime: expected BO_");
    }
    const std::optional<std::int64_t> id = c.integer();
    DbcMessage* m = id ? message_by_raw_id(*id) : nullptr;
    const std::optional<std::int64_t> value = c.integer();
    if (m == nullptr || !value || *value < 0) {
      return fail(line, "BA_ GenMsgCycleTime: unknown message or bad value");
    }
    m->cycle_ms = static_cast<std::uint32_t>(*value);
    return true;
  }

  DbcFile& file_;
  DbcDiagnostic* diagnostic_;
};

bool quotes_balanced(std::string_view text) {
  bool inside = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\\' && inside) {
      ++i;
    } else if (text[i] == '"') {
      inside = !inside;
    }
  }
  return !inside;
}

}  // namespace

Result<DbcFile> parse_dbc(std::string_view text, DbcDiagnostic* diagnostic) {
  DbcFile file;
  Parser parser(file, diagnostic);
  std::string statement;
  int statement_line = 0;
  int line_number = 0;
  bool in_ns_block = false;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') {
      line.remove_suffix(1);
    }
    if (statement.empty()) {
      // NS_ lists keywords on indented lines (CM_, BA_ ...): they are not statements.
      const bool indented = !line.empty() && (line.front() == ' ' || line.front() == '\t');
      if (in_ns_block && indented) {
        continue;
      }
      in_ns_block = line.substr(0, 3) == "NS_";
      statement_line = line_number;
    } else {
      statement += '\n';
    }
    statement += line;
    if (!quotes_balanced(statement)) {
      continue;  // a string spans lines
    }
    if (!parser.statement(statement, statement_line)) {
      return Error{ErrorCode::kMalformed, 0, kSyntaxText};
    }
    statement.clear();
  }
  if (!statement.empty()) {
    parser.fail(statement_line, "unterminated string");
    return Error{ErrorCode::kMalformed, 0, kSyntaxText};
  }
  return file;
}

Result<DbcFile> load_dbc(const std::string& path, DbcDiagnostic* diagnostic) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (diagnostic != nullptr) {
      *diagnostic = {0, "cannot open " + path};
    }
    return Error{ErrorCode::kNotFound, 0, "dbc: cannot open file"};
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_dbc(text.str(), diagnostic);
}

Result<std::int64_t> dbc_extract_raw(const DbcSignal& signal, std::span<const std::uint8_t> data) {
  if (!signal.little_endian) {
    return Error{ErrorCode::kNotSupported, 0, "dbc: Motorola signals are not supported"};
  }
  if (signal.length == 0 || signal.length > 64 ||
      signal.start_bit + signal.length > data.size() * 8) {
    return invalid_argument("dbc: signal outside the payload");
  }
  std::uint64_t raw = 0;
  for (std::uint32_t i = 0; i < signal.length; ++i) {
    const std::uint32_t bit = signal.start_bit + i;
    if (((data[bit / 8] >> (bit % 8)) & 1U) != 0) {
      raw |= std::uint64_t{1} << i;
    }
  }
  if (signal.is_signed && signal.length < 64 && ((raw >> (signal.length - 1)) & 1U) != 0) {
    raw |= ~((std::uint64_t{1} << signal.length) - 1U);
  }
  return static_cast<std::int64_t>(raw);
}

Result<void> dbc_insert_raw(const DbcSignal& signal, std::int64_t raw,
                            std::span<std::uint8_t> data) {
  if (!signal.little_endian) {
    return Error{ErrorCode::kNotSupported, 0, "dbc: Motorola signals are not supported"};
  }
  if (signal.length == 0 || signal.length > 64 ||
      signal.start_bit + signal.length > data.size() * 8) {
    return invalid_argument("dbc: signal outside the payload");
  }
  const auto bits = static_cast<std::uint64_t>(raw);
  for (std::uint32_t i = 0; i < signal.length; ++i) {
    const std::uint32_t bit = signal.start_bit + i;
    const auto mask = static_cast<std::uint8_t>(1U << (bit % 8));
    if (((bits >> i) & 1U) != 0) {
      data[bit / 8] = static_cast<std::uint8_t>(data[bit / 8] | mask);
    } else {
      data[bit / 8] = static_cast<std::uint8_t>(data[bit / 8] & ~mask);
    }
  }
  return ok();
}

}  // namespace forklift::vehicle
