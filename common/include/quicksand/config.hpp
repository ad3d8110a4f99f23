// Loading configuration: protobuf text format with file:line:col errors, unknown-field rejection
// and "did you mean" suggestions; `--set path=value` overrides of any scalar field.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace google::protobuf {
class Message;
class FieldDescriptor;
}  // namespace google::protobuf

namespace qs {

// Where each field of a parsed message was set, so that semantic checks can point at it.
class SourceMap {
 public:
  // path like "coupling.implicit.max_iterations" -> "file:line:col"
  void set(const std::string& path, std::string location) { where_[path] = std::move(location); }
  bool has(const std::string& path) const { return where_.count(path) > 0; }
  // The location of `path`, or of its nearest set ancestor, or the file.
  std::string where(const std::string& path) const;
  std::string file;

 private:
  std::map<std::string, std::string> where_;
};

// Parses `text` (read from `file`) into `msg`. Throws ConfigError at the first problem.
void parse_textproto(const std::string& text, const std::string& file, google::protobuf::Message* msg,
                     SourceMap* map = nullptr);
// Reads and parses a file. Throws ConfigError (missing file, bad syntax, unknown field, ...).
std::string read_file(const std::string& path);
void load_textproto(const std::string& path, google::protobuf::Message* msg, SourceMap* map = nullptr);

// Applies one override "a.b.c=value" to a scalar (or enum, or repeated-scalar element a.b[2])
// field. Throws ConfigError naming the override, with a suggestion for a misspelled name.
// `prefix` is put back in front of the path in messages (a node gets "materials[0].x=1" for the
// user's --set dem.materials[0].x=1).
void apply_override(google::protobuf::Message* msg, const std::string& assignment, SourceMap* map = nullptr,
                    const std::string& prefix = "");

// A scene's text cut along its role sections (docs/config.md; docs/decisions.md, "Who parses a
// node's settings"). In `section { ... }` at the top level, for each name in `sections`, the block
// `keep { ... }` (the coordinator's launch block) is the coordinator's and everything else is the
// node's settings. Both texts keep the length and the line breaks of the original, with what is
// not theirs blanked to spaces, so that a parser's line:col in either is the line:col in the file.
struct SceneSections {
  std::string coordinator_text;                // the node settings blanked
  std::map<std::string, std::string> settings;  // section name -> the text with all but its settings blanked
};
// Throws ConfigError (at file:line:col) on an unterminated string or block.
SceneSections split_sections(const std::string& text, const std::string& file,
                             const std::vector<std::string>& sections, const std::string& keep = "launch");
// True when `text` holds anything but blanks and comments.
bool has_content(const std::string& text);

// Prints a message in text format (the resolved scene).
std::string to_textproto(const google::protobuf::Message& msg);

// The nearest of `candidates` to `word` by edit distance, or "" when none is close.
std::string nearest(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace qs
