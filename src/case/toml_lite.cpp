#include "case/toml_lite.hpp"

#include <cctype>
#include <charconv>
#include <system_error>
#include <utility>

#include "mps/case.hpp"

namespace mps::toml {
namespace {

bool is_bare_key_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-';
}

// Characters that may appear in a bare token: numbers, true/false, and the junk that
// must be reported as one word rather than character by character.
bool is_word_char(char c) {
  return is_bare_key_char(c) || c == '.' || c == '+';
}

// Walks over one line; every error carries the line's prefix ("FILE:LINE: ").
class LineScanner {
 public:
  LineScanner(std::string_view line, std::string error_prefix)
      : line_(line), prefix_(std::move(error_prefix)) {}

  // Errors from here on also name the key being read.
  void add_to_prefix(const std::string& context) { prefix_ += context; }

  bool at_end() const { return pos_ >= line_.size(); }
  char peek() const { return at_end() ? '\0' : line_[pos_]; }
  std::size_t pos() const { return pos_; }
  void advance() { ++pos_; }
  std::string_view slice(std::size_t from) const { return line_.substr(from, pos_ - from); }
  std::string_view rest() const { return line_.substr(pos_); }

  void skip_space() {
    while (!at_end() && (line_[pos_] == ' ' || line_[pos_] == '\t' || line_[pos_] == '\r')) {
      ++pos_;
    }
  }

  // True when only blanks or a comment remain.
  bool at_line_end() {
    skip_space();
    return at_end() || peek() == '#';
  }

  std::string_view read_while(bool (*accept)(char)) {
    const std::size_t from = pos_;
    while (!at_end() && accept(line_[pos_])) ++pos_;
    return slice(from);
  }

  [[noreturn]] void fail(const std::string& reason) const { throw CaseError(prefix_ + reason); }

 private:
  std::string_view line_;
  std::size_t pos_ = 0;
  std::string prefix_;
};

// Accepts [+-]digits[.digits][(e|E)[+-]digits], the number forms case files use.
bool is_number_syntax(std::string_view s, bool& is_integer) {
  std::size_t i = 0;
  auto digits = [&] {
    const std::size_t from = i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i])) != 0) ++i;
    return i > from;
  };
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
  if (!digits()) return false;
  is_integer = true;
  if (i < s.size() && s[i] == '.') {
    ++i;
    if (!digits()) return false;
    is_integer = false;
  }
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
    if (!digits()) return false;
    is_integer = false;
  }
  return i == s.size();
}

double to_number(std::string_view token, bool& is_integer, const LineScanner& scan) {
  if (!is_number_syntax(token, is_integer)) {
    scan.fail("bad number '" + std::string(token) + "'");
  }
  // from_chars takes no leading '+'.
  if (token.front() == '+') token.remove_prefix(1);
  double value = 0;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (error != std::errc() || end != token.data() + token.size()) {
    scan.fail("number out of range '" + std::string(token) + "'");
  }
  return value;
}

std::string read_string(LineScanner& scan) {
  scan.advance();  // opening quote
  std::string out;
  while (!scan.at_end() && scan.peek() != '"') {
    char c = scan.peek();
    scan.advance();
    if (c == '\\') {
      const char escaped = scan.peek();
      if (scan.at_end()) break;
      scan.advance();
      switch (escaped) {
        case '"':
          c = '"';
          break;
        case '\\':
          c = '\\';
          break;
        case 'n':
          c = '\n';
          break;
        case 't':
          c = '\t';
          break;
        default:
          scan.fail(std::string("unknown escape '\\") + escaped + "' in string");
      }
    }
    out.push_back(c);
  }
  if (scan.at_end()) scan.fail("unterminated string");
  scan.advance();  // closing quote
  return out;
}

std::vector<double> read_array(LineScanner& scan) {
  scan.advance();  // '['
  std::vector<double> out;
  while (true) {
    if (scan.at_line_end()) scan.fail("unterminated array (an array must close on its line)");
    if (scan.peek() == ']') break;
    const std::string_view token = scan.read_while(is_word_char);
    if (token.empty()) {
      scan.fail("arrays hold numbers only (got '" + std::string(scan.rest()) + "')");
    }
    bool is_integer = false;
    out.push_back(to_number(token, is_integer, scan));
    if (scan.at_line_end()) scan.fail("unterminated array (an array must close on its line)");
    if (scan.peek() == ',') {
      scan.advance();
    } else if (scan.peek() != ']') {
      scan.fail("expected ',' or ']' in array (got '" + std::string(scan.rest()) + "')");
    }
  }
  scan.advance();  // ']'
  return out;
}

void read_word(LineScanner& scan, Value& value) {
  const std::string_view word = scan.read_while(is_word_char);
  if (word == "true" || word == "false") {
    value.kind = Value::Kind::kBool;
    value.boolean = word == "true";
    return;
  }
  if (word.empty() || !(std::isdigit(static_cast<unsigned char>(word.front())) != 0 ||
                        word.front() == '-' || word.front() == '+')) {
    scan.fail("expected a number, true/false, \"string\" or [array] (got '" +
              std::string(word.empty() ? scan.rest() : word) + "')");
  }
  value.kind = Value::Kind::kNumber;
  value.number = to_number(word, value.is_integer, scan);
}

// Reads one value and insists that only blanks or a comment follow it.
Value read_value(LineScanner& scan, int line) {
  Value value;
  value.line = line;
  scan.skip_space();
  const std::size_t from = scan.pos();
  if (scan.peek() == '"') {
    value.kind = Value::Kind::kString;
    value.string = read_string(scan);
  } else if (scan.peek() == '[') {
    value.kind = Value::Kind::kArray;
    value.array = read_array(scan);
  } else {
    read_word(scan, value);
  }
  value.text = std::string(scan.slice(from));
  if (!scan.at_line_end()) {
    scan.fail("unexpected text after value: '" + std::string(scan.rest()) + "'");
  }
  return value;
}

std::string read_section_header(LineScanner& scan) {
  scan.advance();  // '['
  scan.skip_space();
  const std::string name(scan.read_while(is_bare_key_char));
  scan.skip_space();
  if (name.empty() || scan.peek() != ']') {
    scan.fail("bad section header (expected [name] with letters, digits, '_' or '-')");
  }
  scan.advance();
  if (!scan.at_line_end()) {
    scan.fail("unexpected text after [" + name + "]: '" + std::string(scan.rest()) + "'");
  }
  return name;
}

class DocumentParser {
 public:
  explicit DocumentParser(const std::string& path) { doc_.path = path; }

  void parse_line(std::string_view text, int line) {
    const std::string prefix = doc_.path + ":" + std::to_string(line) + ": ";
    LineScanner scan(text, prefix);
    if (scan.at_line_end()) return;
    if (scan.peek() == '[') {
      open_section(read_section_header(scan), line, scan);
      return;
    }
    const std::string key(scan.read_while(is_bare_key_char));
    if (key.empty()) {
      scan.fail("expected 'key = value', '[section]' or a comment (got '" +
                std::string(scan.rest()) + "')");
    }
    scan.skip_space();
    if (scan.peek() != '=') scan.fail("expected '=' after key '" + key + "'");
    scan.advance();
    if (section_ == nullptr) scan.fail("key '" + key + "' outside any [section]");
    scan.add_to_prefix("key '" + section_name_ + "." + key + "': ");
    Value value = read_value(scan, line);
    const auto [it, inserted] = section_->values.emplace(key, std::move(value));
    if (!inserted) {
      scan.fail("duplicate key (first at line " + std::to_string(it->second.line) + ")");
    }
  }

  Document take() { return std::move(doc_); }

 private:
  void open_section(const std::string& name, int line, const LineScanner& scan) {
    const auto [it, inserted] = doc_.sections.emplace(name, Section{line, {}});
    if (!inserted) {
      scan.fail("duplicate section [" + name + "] (first at line " +
                std::to_string(it->second.line) + ")");
    }
    section_ = &it->second;
    section_name_ = name;
  }

  Document doc_;
  Section* section_ = nullptr;  // the [section] that keys go into
  std::string section_name_;
};

}  // namespace

Document parse(std::string_view text, const std::string& path) {
  DocumentParser parser(path);
  int line = 1;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    parser.parse_line(text.substr(start, end - start), line);
    start = end + 1;
    ++line;
  }
  return parser.take();
}

Value parse_value(std::string_view text, const std::string& error_prefix, int line) {
  LineScanner scan(text, error_prefix);
  if (scan.at_line_end()) scan.fail("missing value");
  return read_value(scan, line);
}

const char* kind_name(Value::Kind kind) {
  switch (kind) {
    case Value::Kind::kNumber:
      return "a number";
    case Value::Kind::kBool:
      return "a bool";
    case Value::Kind::kString:
      return "a string";
    case Value::Kind::kArray:
      return "an array";
  }
  return "a value";
}

}  // namespace mps::toml
