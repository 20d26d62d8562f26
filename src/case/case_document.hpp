// A case file as the loader reads it: TOML (parsed by toml++, Debian's
// libtomlplusplus-dev) whose top level holds [section] tables of `key = value`, where a
// value is a number, a bool, a "string" or an array of numbers. Every value keeps the
// line it came from and its text as written, so that the loader can say where a bad
// value is and what it was.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace mps::casefile {

struct Value {
  enum class Kind { kNumber, kBool, kString, kArray };

  Kind kind = Kind::kNumber;
  double number = 0;
  bool is_integer = false;  // a number written without '.' or exponent
  bool boolean = false;
  std::string string;         // unescaped contents of a "string"
  std::vector<double> array;  // elements of an array (numbers only)
  int line = 0;               // 1-based line in the file
  std::string text;           // the value as written, for "(got ...)" in messages
  std::string origin;         // where it came from when not the file (a --set override)
};

struct Section {
  int line = 0;  // line of the [section] header
  std::map<std::string, Value> values;
};

struct Document {
  std::string path;
  std::map<std::string, Section> sections;
  // [[name]] arrays of tables (any number of objects of one kind), in file order.
  std::map<std::string, std::vector<Section>> arrays;
};

// Parses a whole file. Throws CaseError "PATH:LINE: key 'section.key': reason" (the key
// where the line has one) on a TOML syntax error, a duplicate section or key, a value
// outside a section, or a value that is not a number, bool, string or array of numbers.
Document parse(std::string_view text, const std::string& path);

// Parses one value (the right-hand side of `key = value`, as in --set). Errors throw
// CaseError whose message is error_prefix followed by the reason.
Value parse_value(std::string_view text, const std::string& error_prefix, int line);

// Human-readable name of a value kind ("number", "string", ...).
const char* kind_name(Value::Kind kind);

}  // namespace mps::casefile
