#include "case/case_document.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 0
#include <toml++/toml.h>

#include "mps/case.hpp"

namespace mps::casefile {
namespace {

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t from = 0;
  while (from <= text.size()) {
    const std::size_t end = text.find('\n', from);
    lines.push_back(text.substr(from, end == std::string_view::npos ? text.npos : end - from));
    if (end == std::string_view::npos) break;
    from = end + 1;
  }
  return lines;
}

std::string trim(std::string_view s) {
  const std::size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string_view::npos) return "";
  const std::size_t b = s.find_last_not_of(" \t\r");
  return std::string(s.substr(a, b - a + 1));
}

// "section.key" of a `key = value` line, from the line and the last [section] header
// above it; "" when the line holds no key.
std::string key_at(const std::vector<std::string_view>& lines, std::size_t line) {
  if (line == 0 || line > lines.size()) return "";
  const std::string text = trim(lines[line - 1]);
  const std::size_t equals = text.find('=');
  if (text.empty() || text[0] == '[' || text[0] == '#' || equals == std::string::npos) return "";
  std::string section;
  for (std::size_t k = line - 1; k-- > 0;) {
    const std::string header = trim(lines[k]);
    if (header.size() > 2 && header.front() == '[' && header[1] != '[') {
      section = trim(std::string_view(header).substr(1, header.find(']') - 1));
      break;
    }
  }
  const std::string key = trim(std::string_view(text).substr(0, equals));
  return section.empty() ? key : section + "." + key;
}

// The text of a value as written: its source region on its first line.
std::string source_text(const std::vector<std::string_view>& lines, const toml::source_region& r) {
  if (r.begin.line == 0 || r.begin.line > lines.size()) return "";
  const std::string_view line = lines[r.begin.line - 1];
  const std::size_t from = r.begin.column > 0 ? r.begin.column - 1 : 0;
  std::size_t to = line.size();
  if (r.end.line == r.begin.line && r.end.column > r.begin.column) to = r.end.column - 1;
  if (from >= line.size()) return "";
  return trim(line.substr(from, to - from));
}

class Converter {
 public:
  Converter(std::string_view text, std::string path, int fixed_line)
      : lines_(split_lines(text)), path_(std::move(path)), fixed_line_(fixed_line) {}

  Value value(const toml::node& node, const std::string& prefix) const {
    Value v;
    v.line = fixed_line_ >= 0 ? fixed_line_ : int(node.source().begin.line);
    v.text = fixed_line_ >= 0 ? fixed_text_ : source_text(lines_, node.source());
    if (const auto* i = node.as_integer()) {
      v.kind = Value::Kind::kNumber;
      v.number = double(i->get());
      v.is_integer = true;
    } else if (const auto* f = node.as_floating_point()) {
      v.kind = Value::Kind::kNumber;
      v.number = f->get();
      if (!std::isfinite(v.number)) throw CaseError(prefix + "the number must be finite");
    } else if (const auto* b = node.as_boolean()) {
      v.kind = Value::Kind::kBool;
      v.boolean = b->get();
    } else if (const auto* s = node.as_string()) {
      v.kind = Value::Kind::kString;
      v.string = s->get();
    } else if (const auto* a = node.as_array()) {
      v.kind = Value::Kind::kArray;
      for (const toml::node& e : *a) {
        const Value element = value(e, prefix);
        if (element.kind != Value::Kind::kNumber)
          throw CaseError(prefix + "arrays hold numbers only (got " + v.text + ")");
        v.array.push_back(element.number);
      }
    } else {
      throw CaseError(prefix + "must be a number, bool, string or array of numbers (got " + v.text +
                      ")");
    }
    return v;
  }

  std::string where(const toml::source_region& r) const {
    return path_ + ":" + std::to_string(r.begin.line) + ": ";
  }
  std::string where_key(const toml::source_region& r, const std::string& key) const {
    return where(r) + (key.empty() ? "" : "key '" + key + "': ");
  }
  const std::vector<std::string_view>& lines() const { return lines_; }
  void set_fixed_text(std::string text) { fixed_text_ = std::move(text); }

 private:
  std::vector<std::string_view> lines_;
  std::string path_;
  int fixed_line_;  // >= 0: every value gets this line (a --set value has none)
  std::string fixed_text_;
};

// The line (1-based) of an array opened on a `key = [` line above `line` and not
// closed on it: TOML arrays may span lines, so toml++ reports where it gave up.
std::size_t open_array_line(const std::vector<std::string_view>& lines, std::size_t line) {
  for (std::size_t k = std::min(line, lines.size()); k-- > 0;) {
    const std::string text = trim(lines[k]);
    const std::size_t equals = text.find('=');
    if (equals == std::string::npos) continue;
    int depth = 0;
    for (std::size_t i = equals; i < text.size() && text[i] != '#'; ++i)
      depth += text[i] == '[' ? 1 : (text[i] == ']' ? -1 : 0);
    return depth > 0 ? k + 1 : 0;
  }
  return 0;
}

// The first line above `line` in the same section that sets the same key.
std::size_t first_definition(const std::vector<std::string_view>& lines, std::size_t line) {
  const std::string key = key_at(lines, line);
  for (std::size_t k = 1; k < line; ++k)
    if (key_at(lines, k) == key) return k;
  return 0;
}

// toml++'s description, with the key the failing line holds and, for the two errors
// whose cause lies on another line, that line.
[[noreturn]] void fail_parse(const toml::parse_error& e, const Converter& c) {
  toml::source_region r = e.source();
  const std::string what(e.description());
  std::string reason = what;
  if (what.find("parsing array") != std::string::npos) {
    if (const std::size_t open = open_array_line(c.lines(), r.begin.line); open > 0) {
      reason = "unterminated array (no ']' before line " + std::to_string(r.begin.line) +
               "; toml++: " + what + ")";
      r.begin.line = toml::source_index(open);
    }
  } else if (what.find("cannot redefine") != std::string::npos) {
    if (const std::size_t first = first_definition(c.lines(), r.begin.line); first > 0)
      reason = "duplicate key (first at line " + std::to_string(first) + ")";
  } else if (what.find("parsing string") != std::string::npos) {
    reason = "bad or unterminated string (toml++: " + what + ")";
  }
  throw CaseError(c.where_key(r, key_at(c.lines(), r.begin.line)) + reason);
}

}  // namespace

Document parse(std::string_view text, const std::string& path) {
  const Converter c(text, path, -1);
  toml::parse_result parsed = toml::parse(text, path);
  if (!parsed) fail_parse(parsed.error(), c);
  const toml::table& root = parsed.table();
  Document doc;
  doc.path = path;
  for (const auto& [name, node] : root) {
    const std::string section_name(name.str());
    const auto read_section = [&](const toml::table& table, const std::string& label) {
      Section section;
      section.line = int(table.source().begin.line);
      for (const auto& [key, value] : table) {
        const std::string dotted = label + "." + std::string(key.str());
        if (value.is_table())
          throw CaseError(c.where(value.source()) + "unknown section [" + dotted + "]");
        section.values.emplace(std::string(key.str()),
                               c.value(value, c.where_key(value.source(), dotted)));
      }
      return section;
    };
    if (const toml::table* table = node.as_table()) {
      doc.sections[section_name] = read_section(*table, section_name);
    } else if (node.is_array_of_tables()) {
      std::vector<Section>& items = doc.arrays[section_name];
      for (const toml::node& item : *node.as_array())
        items.push_back(read_section(*item.as_table(), section_name));
    } else {
      throw CaseError(c.where(node.source()) + "key '" + section_name +
                      "': a value outside a [section]");
    }
  }
  return doc;
}

Value parse_value(std::string_view text, const std::string& error_prefix, int line) {
  const std::string document = "value = " + std::string(text);
  toml::parse_result parsed = toml::parse(document);
  if (!parsed) throw CaseError(error_prefix + std::string(parsed.error().description()));
  Converter c(document, "", line);
  c.set_fixed_text(trim(text));
  return c.value(*parsed.table().get("value"), error_prefix);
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

}  // namespace mps::casefile
