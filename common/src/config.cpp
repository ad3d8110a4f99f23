#include "quicksand/config.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>

#include <fmt/format.h>

#include "quicksand/error.hpp"

namespace qs {
namespace gp = google::protobuf;

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (same ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::vector<std::string> field_names(const gp::Descriptor* d) {
  std::vector<std::string> names;
  for (int i = 0; i < d->field_count(); ++i) names.push_back(d->field(i)->name());
  return names;
}

std::vector<std::string> enum_names(const gp::EnumDescriptor* e) {
  std::vector<std::string> names;
  for (int i = 0; i < e->value_count(); ++i) names.push_back(e->value(i)->name());
  return names;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string suggestion(const std::string& word, const std::vector<std::string>& candidates,
                       const std::string& what) {
  const std::string n = nearest(word, candidates);
  if (!n.empty()) return fmt::format("did you mean '{}'?", n);
  return fmt::format("valid {}: {}", what, join(candidates, ", "));
}

// Turns a parser message into the four-part error with a suggestion where one can be made.
class Collector final : public gp::io::ErrorCollector {
 public:
  Collector(std::string file, const gp::Descriptor* root, const std::string& text)
      : file_(std::move(file)), root_(root), text_(text) {}
  void AddError(int line, gp::io::ColumnNumber column, const std::string& message) override {
    if (error_) return;  // the first error is the one that matters
    std::string where = fmt::format("{}:{}:{}", file_, line + 1, column + 1);
    static const std::regex no_field(R"re(Message type "([^"]+)" has no field named "([^"]+)")re");
    static const std::regex bad_enum(R"re(Unknown enumeration value of "([^"]+)" for field "([^"]+)")re");
    std::smatch m;
    if (std::regex_search(message, m, no_field)) {
      // The parser reports the position after the name; point at the name itself.
      if (auto at = locate_before(m[2], line, column))
        where = fmt::format("{}:{}:{}", file_, at->first, at->second);
      const auto* d = gp::DescriptorPool::generated_pool()->FindMessageTypeByName(m[1]);
      std::vector<std::string> names = d ? field_names(d) : std::vector<std::string>{};
      error_.emplace(where, fmt::format("unknown field '{}' in {}", m[2].str(), m[1].str()),
                     "unknown fields are errors (a misspelt name would otherwise be ignored)",
                     suggestion(m[2], names, "fields here"));
    } else if (std::regex_search(message, m, bad_enum)) {
      // The parser reports the position after the value; point at the value itself.
      if (auto at = locate_before(m[1], line, column))
        where = fmt::format("{}:{}:{}", file_, at->first, at->second);
      std::vector<std::string> names = enum_values_of_field(root_, m[2]);
      error_.emplace(where, fmt::format("'{}' is not a valid value of field '{}'", m[1].str(), m[2].str()),
                     "an enum field takes one of its listed names", suggestion(m[1], names, "values"));
    } else {
      error_.emplace(where, message, "the file must be protobuf text format (docs/config.md)",
                     "correct the syntax at that position");
    }
  }
  void AddWarning(int, gp::io::ColumnNumber, const std::string&) override {}
  std::optional<ConfigError> error_;

 private:
  // The enum values of the first field with this name reachable from `d`.
  static std::vector<std::string> enum_values_of_field(const gp::Descriptor* d, const std::string& field) {
    std::vector<const gp::Descriptor*> todo{d};
    std::vector<const gp::Descriptor*> seen;
    while (!todo.empty()) {
      const auto* cur = todo.back();
      todo.pop_back();
      if (std::find(seen.begin(), seen.end(), cur) != seen.end()) continue;
      seen.push_back(cur);
      for (int i = 0; i < cur->field_count(); ++i) {
        const auto* f = cur->field(i);
        if (f->name() == field && f->enum_type()) return enum_names(f->enum_type());
        if (f->message_type()) todo.push_back(f->message_type());
      }
    }
    return {};
  }
  // 1-based line and column of the last `word` that starts before (line, column), 0-based.
  std::optional<std::pair<int, int>> locate_before(const std::string& word, int line, int column) const {
    std::size_t offset = 0;
    for (int l = 0; l < line && offset != std::string::npos; ++l) {
      offset = text_.find('\n', offset);
      if (offset != std::string::npos) ++offset;
    }
    if (offset == std::string::npos) offset = text_.size();
    // The parser's column counts a tab as a move to the next multiple of 8: walk the line to turn
    // it back into a byte offset.
    std::size_t eol = text_.find('\n', offset);
    if (eol == std::string::npos) eol = text_.size();
    std::size_t limit = offset;
    for (int col = 0; limit < eol && col < column; ++limit)
      col = text_[limit] == '\t' ? (col / 8 + 1) * 8 : col + 1;
    // The last whole-word occurrence that starts before the limit.
    auto ident = [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_'; };
    std::size_t pos = limit;
    for (;;) {
      pos = text_.rfind(word, pos);
      if (pos == std::string::npos) return std::nullopt;
      const std::size_t end = pos + word.size();
      if ((pos == 0 || !ident(text_[pos - 1])) && (end >= text_.size() || !ident(text_[end]))) break;
      if (pos == 0) return std::nullopt;
      --pos;
    }
    const int l = 1 + static_cast<int>(std::count(text_.begin(), text_.begin() + pos, '\n'));
    const std::size_t bol = text_.rfind('\n', pos == 0 ? 0 : pos - 1);
    const int c = static_cast<int>(bol == std::string::npos || pos == 0 ? pos + 1 : pos - bol);
    return std::make_pair(l, c);
  }
  std::string file_;
  const gp::Descriptor* root_;
  const std::string& text_;
};

void fill_source_map(const gp::Message& msg, const gp::TextFormat::ParseInfoTree* tree,
                     const std::string& prefix, const std::string& file, SourceMap* map) {
  const auto* refl = msg.GetReflection();
  std::vector<const gp::FieldDescriptor*> fields;
  refl->ListFields(msg, &fields);
  for (const auto* f : fields) {
    const std::string base = prefix.empty() ? f->name() : prefix + "." + f->name();
    const int n = f->is_repeated() ? refl->FieldSize(msg, f) : 1;
    for (int i = 0; i < n; ++i) {
      const std::string path = f->is_repeated() ? fmt::format("{}[{}]", base, i) : base;
      auto loc = tree->GetLocation(f, f->is_repeated() ? i : -1);
      if (loc.line >= 0) map->set(path, fmt::format("{}:{}:{}", file, loc.line + 1, loc.column + 1));
      if (f->is_repeated() && i == 0 && loc.line >= 0)
        map->set(base, fmt::format("{}:{}:{}", file, loc.line + 1, loc.column + 1));
      if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE) {
        const auto* nested = tree->GetTreeForNested(f, f->is_repeated() ? i : -1);
        const gp::Message& sub =
            f->is_repeated() ? refl->GetRepeatedMessage(msg, f, i) : refl->GetMessage(msg, f);
        if (nested) fill_source_map(sub, nested, path, file, map);
      }
    }
  }
}

}  // namespace

std::string nearest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  return best_d <= limit ? best : std::string();
}

std::string SourceMap::where(const std::string& path) const {
  std::string p = path;
  while (!p.empty()) {
    auto it = where_.find(p);
    if (it != where_.end()) return it->second;
    const auto dot = p.find_last_of('.');
    if (dot == std::string::npos) break;
    p = p.substr(0, dot);
  }
  return file.empty() ? std::string("(scene)") : file;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError(path, "cannot open the file", "the path must name a readable file",
                      "check the path (relative paths start from the current folder)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void parse_textproto(const std::string& text, const std::string& file, gp::Message* msg, SourceMap* map) {
  Collector collector(file, msg->GetDescriptor(), text);
  gp::TextFormat::Parser parser;
  parser.RecordErrorsTo(&collector);
  gp::TextFormat::ParseInfoTree tree;
  parser.WriteLocationsTo(&tree);
  const bool ok = parser.ParseFromString(text, msg);
  if (collector.error_) throw *collector.error_;
  if (!ok) throw ConfigError(file, "cannot parse the file", "protobuf text format", "check it");
  if (map) {
    map->file = file;
    fill_source_map(*msg, &tree, "", file, map);
  }
}

void load_textproto(const std::string& path, gp::Message* msg, SourceMap* map) {
  parse_textproto(read_file(path), path, msg, map);
}

std::string to_textproto(const gp::Message& msg) {
  std::string out;
  gp::TextFormat::Printer printer;
  printer.SetUseShortRepeatedPrimitives(true);
  printer.PrintToString(msg, &out);
  return out;
}

namespace {

struct PathPart {
  std::string name;
  int index = -1;  // [i], or -1
};

std::vector<PathPart> split_path(const std::string& path, const std::string& where) {
  std::vector<PathPart> parts;
  static const std::regex part_re(R"(^([A-Za-z_][A-Za-z0-9_]*)(\[([0-9]{1,9})\])?$)");
  std::size_t at = 0;
  for (;;) {
    // Split on every dot, so that an empty part ("a..b", "a.b.") is refused, not skipped.
    const auto dot = path.find('.', at);
    const std::string item = path.substr(at, dot == std::string::npos ? std::string::npos : dot - at);
    std::smatch m;
    if (!std::regex_match(item, m, part_re))
      throw ConfigError(where, fmt::format("'{}' is not a field name", item),
                        "a --set path is field names separated by dots, a repeated one with [i]",
                        "write it like coupling.implicit.max_iterations=30");
    parts.push_back(PathPart{m[1], m[3].matched ? std::stoi(m[3]) : -1});  // at most 9 digits: fits
    if (dot == std::string::npos) break;
    at = dot + 1;
  }
  if (parts.empty())
    throw ConfigError(where, "the path is empty", "--set takes PATH=VALUE",
                      "write it like time.window_s=1e-3");
  return parts;
}

template <typename T>
T parse_number(const std::string& value, const std::string& where, const char* type) {
  const char* s = value.c_str();
  char* end = nullptr;
  errno = 0;
  T out{};
  if constexpr (std::is_floating_point_v<T>) {
    const double v = std::strtod(s, &end);
    // strtod sets ERANGE for denormals too; only an overflow is out of range.
    errno = std::isinf(v) && value.find("inf") == std::string::npos ? ERANGE : 0;
    out = static_cast<T>(v);
    if (std::isfinite(v) && !std::isfinite(static_cast<double>(out))) errno = ERANGE;  // float overflow
  } else if constexpr (std::is_signed_v<T>) {
    const long long v = std::strtoll(s, &end, 10);
    out = static_cast<T>(v);
    if (static_cast<long long>(out) != v) errno = ERANGE;
  } else {
    if (value.find('-') != std::string::npos) errno = ERANGE;
    const unsigned long long v = std::strtoull(s, &end, 10);
    out = static_cast<T>(v);
    if (static_cast<unsigned long long>(out) != v) errno = ERANGE;
  }
  if (value.empty() || *end != '\0' || errno == ERANGE)
    throw ConfigError(where, fmt::format("'{}' is not a valid {}", value, type),
                      fmt::format("this field holds a {}", type), "give a number in range");
  return out;
}

}  // namespace

void apply_override(gp::Message* msg, const std::string& assignment, SourceMap* map, const std::string& prefix) {
  const std::string where = "--set " + prefix + assignment;
  const auto eq = assignment.find('=');
  if (eq == std::string::npos)
    throw ConfigError(where, "no '=' in the override", "--set takes PATH=VALUE",
                      "write it like time.window_s=1e-3");
  const std::string path = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const auto parts = split_path(path, where);

  gp::Message* cur = msg;
  std::string walked;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const auto& part = parts[k];
    const auto* desc = cur->GetDescriptor();
    const auto* refl = cur->GetReflection();
    const auto* f = desc->FindFieldByName(part.name);
    if (!f)
      throw ConfigError(where,
                        fmt::format("no field '{}' in {}{}", part.name, desc->full_name(),
                                    walked.empty() ? "" : " (at '" + walked + "')"),
                        "a --set path names fields of the scene from its top",
                        suggestion(part.name, field_names(desc), "fields here"));
    walked += (walked.empty() ? "" : ".") + part.name;
    const bool last = k + 1 == parts.size();
    if (f->is_repeated() && part.index < 0 && (!last || f->cpp_type() != gp::FieldDescriptor::CPPTYPE_STRING))
      throw ConfigError(where, fmt::format("'{}' is a repeated field", walked),
                        "an element of a repeated field is named with [i]",
                        fmt::format("write {}[0]", walked));
    if (!f->is_repeated() && part.index >= 0)
      throw ConfigError(where, fmt::format("'{}' is not a repeated field", walked),
                        "only repeated fields take [i]", fmt::format("write {}", walked));
    if (f->is_repeated() && part.index >= 0 && part.index > refl->FieldSize(*cur, f))
      throw ConfigError(where,
                        fmt::format("'{}' has {} elements; [{}] is past the end", walked,
                                    refl->FieldSize(*cur, f), part.index),
                        "[i] may name an element or the one after the last (to append)",
                        fmt::format("use an index up to {}", refl->FieldSize(*cur, f)));
    const bool append = f->is_repeated() && part.index >= 0 && part.index == refl->FieldSize(*cur, f);
    if (!last) {
      if (f->cpp_type() != gp::FieldDescriptor::CPPTYPE_MESSAGE)
        throw ConfigError(where, fmt::format("'{}' is a value, not a section", walked),
                          "only sections (messages) have fields below them",
                          fmt::format("end the path at {}", walked));
      if (f->is_repeated())
        cur = append ? refl->AddMessage(cur, f) : refl->MutableRepeatedMessage(cur, f, part.index);
      else
        cur = refl->MutableMessage(cur, f);
      walked += part.index >= 0 ? fmt::format("[{}]", part.index) : "";
      continue;
    }
    if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE) {
      // `section={}` makes a section present (selects a oneof member such as rolling.none).
      if (value == "{}" && !f->is_repeated()) {
        refl->MutableMessage(cur, f);
        break;
      }
      throw ConfigError(
          where, fmt::format("'{}' is a section, not a value", walked),
          "--set sets one scalar field, or makes a section present with {}",
          f->message_type()->field_count()
              ? fmt::format("name a field inside it, e.g. {}.{}, or write {}={{}}", walked,
                            f->message_type()->field(0)->name(), walked)
              : fmt::format("write {}={{}} to select it", walked));
    }
    const int idx = part.index;
    auto set = [&](auto setter_single, auto setter_repeated, auto adder, auto v) {
      if (!f->is_repeated())
        (refl->*setter_single)(cur, f, v);
      else if (idx < 0 || append)
        (refl->*adder)(cur, f, v);
      else
        (refl->*setter_repeated)(cur, f, idx, v);
    };
    switch (f->cpp_type()) {
      case gp::FieldDescriptor::CPPTYPE_DOUBLE:
        set(&gp::Reflection::SetDouble, &gp::Reflection::SetRepeatedDouble, &gp::Reflection::AddDouble,
            parse_number<double>(value, where, "number"));
        break;
      case gp::FieldDescriptor::CPPTYPE_FLOAT:
        set(&gp::Reflection::SetFloat, &gp::Reflection::SetRepeatedFloat, &gp::Reflection::AddFloat,
            parse_number<float>(value, where, "number"));
        break;
      case gp::FieldDescriptor::CPPTYPE_INT32:
        set(&gp::Reflection::SetInt32, &gp::Reflection::SetRepeatedInt32, &gp::Reflection::AddInt32,
            parse_number<std::int32_t>(value, where, "32-bit integer"));
        break;
      case gp::FieldDescriptor::CPPTYPE_INT64:
        set(&gp::Reflection::SetInt64, &gp::Reflection::SetRepeatedInt64, &gp::Reflection::AddInt64,
            parse_number<std::int64_t>(value, where, "64-bit integer"));
        break;
      case gp::FieldDescriptor::CPPTYPE_UINT32:
        set(&gp::Reflection::SetUInt32, &gp::Reflection::SetRepeatedUInt32, &gp::Reflection::AddUInt32,
            parse_number<std::uint32_t>(value, where, "non-negative 32-bit integer"));
        break;
      case gp::FieldDescriptor::CPPTYPE_UINT64:
        set(&gp::Reflection::SetUInt64, &gp::Reflection::SetRepeatedUInt64, &gp::Reflection::AddUInt64,
            parse_number<std::uint64_t>(value, where, "non-negative 64-bit integer"));
        break;
      case gp::FieldDescriptor::CPPTYPE_BOOL: {
        bool b;
        // As the text format: true/false, True/False, t/f, 1/0.
        if (value == "true" || value == "True" || value == "t" || value == "1")
          b = true;
        else if (value == "false" || value == "False" || value == "f" || value == "0")
          b = false;
        else
          throw ConfigError(where, fmt::format("'{}' is not a boolean", value), "a boolean is true or false",
                            "write true or false");
        set(&gp::Reflection::SetBool, &gp::Reflection::SetRepeatedBool, &gp::Reflection::AddBool, b);
        break;
      }
      case gp::FieldDescriptor::CPPTYPE_STRING:
        set(&gp::Reflection::SetString, &gp::Reflection::SetRepeatedString, &gp::Reflection::AddString,
            value);
        break;
      case gp::FieldDescriptor::CPPTYPE_ENUM: {
        const auto* ev = f->enum_type()->FindValueByName(value);
        // As the text format, an enum may be given by number.
        if (!ev && !value.empty() && value.find_first_not_of("0123456789") == std::string::npos)
          ev = f->enum_type()->FindValueByNumber(parse_number<int>(value, where, "enum number"));
        if (!ev)
          throw ConfigError(where, fmt::format("'{}' is not a valid value of '{}'", value, walked),
                            "an enum field takes one of its listed names",
                            suggestion(value, enum_names(f->enum_type()), "values"));
        set(&gp::Reflection::SetEnum, &gp::Reflection::SetRepeatedEnum, &gp::Reflection::AddEnum, ev);
        break;
      }
      case gp::FieldDescriptor::CPPTYPE_MESSAGE:
        break;
    }
  }
  if (map) {
    map->set(path, where);
    // Sections the override created point at it too, so that a rule about a section names it.
    std::string prefix = path;
    for (auto dot = prefix.find_last_of('.'); dot != std::string::npos; dot = prefix.find_last_of('.')) {
      prefix = prefix.substr(0, dot);
      if (!map->has(prefix)) map->set(prefix, where);
    }
  }
}

namespace {

// A small scanner of protobuf text format: enough to find blocks, strings and comments.
class Scanner {
 public:
  Scanner(const std::string& text, const std::string& file) : t_(text), file_(file) {}
  std::size_t size() const { return t_.size(); }
  // Skips blanks and # comments from i; returns the next position.
  std::size_t skip(std::size_t i) const {
    while (i < t_.size()) {
      if (t_[i] == '#') {
        while (i < t_.size() && t_[i] != '\n') ++i;
      } else if (std::isspace(static_cast<unsigned char>(t_[i]))) {
        ++i;
      } else {
        break;
      }
    }
    return i;
  }
  static bool ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
  // The end of the token at i (an identifier or number, a string, or one character).
  std::size_t token_end(std::size_t i) const {
    if (t_[i] == '"' || t_[i] == '\'') {
      const char q = t_[i];
      std::size_t k = i + 1;
      for (; k < t_.size() && t_[k] != q && t_[k] != '\n'; ++k)
        if (t_[k] == '\\') ++k;
      if (k >= t_.size() || t_[k] != q)
        throw ConfigError(where(i), "a string is not closed on its line",
                          "text format strings open and close with the same quote on one line",
                          "add the closing quote");
      return k + 1;
    }
    if (ident_char(t_[i]) || t_[i] == '-' || t_[i] == '.') {
      std::size_t k = i + 1;
      while (k < t_.size() && (ident_char(t_[k]) || t_[k] == '.' || t_[k] == '+' || t_[k] == '-')) ++k;
      return k;
    }
    return i + 1;
  }
  // The position after the block that opens at i ('{' or '<').
  std::size_t block_end(std::size_t i) const {
    int depth = 0;
    for (std::size_t k = i; k < t_.size();) {
      k = skip(k);
      if (k >= t_.size()) break;
      const char c = t_[k];
      if (c == '{' || c == '<') ++depth;
      if (c == '}' || c == '>') {
        if (--depth == 0) return k + 1;
      }
      k = token_end(k);
    }
    throw ConfigError(where(i), fmt::format("the block opened by '{}' is not closed", t_[i]),
                      "every { has its }", "close the block");
  }
  std::string where(std::size_t at) const {
    int line = 1, col = 1;
    for (std::size_t k = 0; k < at && k < t_.size(); ++k) {
      if (t_[k] == '\n')
        ++line, col = 1;
      else
        ++col;
    }
    return fmt::format("{}:{}:{}", file_, line, col);
  }
  const std::string& text() const { return t_; }

 private:
  const std::string& t_;
  std::string file_;
};

// Blanks [from, to) of `s`, keeping line breaks and tabs (a tab moves a parser's column).
void blank(std::string& s, std::size_t from, std::size_t to) {
  for (std::size_t k = from; k < to && k < s.size(); ++k)
    if (s[k] != '\n' && s[k] != '\t') s[k] = ' ';
}

}  // namespace

SceneSections split_sections(const std::string& text, const std::string& file,
                             const std::vector<std::string>& sections, const std::string& keep) {
  SceneSections out;
  out.coordinator_text = text;
  const Scanner sc(text, file);
  // The byte ranges of each section's settings.
  std::map<std::string, std::vector<std::pair<std::size_t, std::size_t>>> ranges;
  for (const auto& name : sections) ranges[name];
  std::size_t i = sc.skip(0);
  while (i < sc.size()) {
    const std::size_t end = sc.token_end(i);
    const std::string word = text.substr(i, end - i);
    std::size_t j = sc.skip(end);
    if (j < sc.size() && text[j] == ':') j = sc.skip(j + 1);
    const bool block = j < sc.size() && (text[j] == '{' || text[j] == '<');
    if (block && ranges.count(word)) {
      const std::size_t close = sc.block_end(j);  // after the closing brace
      // Inside: the `keep` blocks are the coordinator's, the rest the node's.
      std::size_t from = j + 1;
      std::size_t k = sc.skip(j + 1);
      while (k < close - 1) {
        const std::size_t e = sc.token_end(k);
        std::size_t b = sc.skip(e);
        if (b < close - 1 && text[b] == ':') b = sc.skip(b + 1);
        if (text.compare(k, e - k, keep) == 0 && e - k == keep.size() && b < close - 1 &&
            (text[b] == '{' || text[b] == '<')) {
          const std::size_t kept_end = sc.block_end(b);
          ranges[word].push_back({from, k});
          from = kept_end;
          k = sc.skip(kept_end);
          continue;
        }
        // Step over a nested block whole, or over one token.
        k = (text[k] == '{' || text[k] == '<') ? sc.block_end(k) : e;
        k = sc.skip(k);
      }
      ranges[word].push_back({from, close - 1});
      i = sc.skip(close);
      continue;
    }
    // Anything else at the top: step over a block whole, or one token.
    i = sc.skip(block ? sc.block_end(j) : end);
  }
  for (const auto& [name, rs] : ranges) {
    std::string node(text.size(), ' ');
    for (std::size_t k = 0; k < text.size(); ++k)
      if (text[k] == '\n' || text[k] == '\t') node[k] = text[k];
    for (const auto& [a, b] : rs) {
      for (std::size_t k = a; k < b; ++k) node[k] = text[k];
      blank(out.coordinator_text, a, b);
    }
    out.settings[name] = std::move(node);
  }
  return out;
}

bool has_content(const std::string& text) {
  const Scanner sc(text, "");
  return sc.skip(0) < text.size();
}

}  // namespace qs
