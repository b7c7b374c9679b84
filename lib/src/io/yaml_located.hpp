#pragma once
// The one way a YAML reader of ours (run configs, target files, camera files) reports a
// mistake: "FILE:LINE:COL: KEY: what" (line and column 1-based, left out when yaml-cpp has
// no mark). Private to the library.

#include <circlecal/error.hpp>

#include <yaml-cpp/yaml.h>

#include <sstream>
#include <string>

namespace circlecal::io_detail {

// "file:line:col" (1-based) of a YAML node's mark; the file alone for a null mark.
inline std::string location(const std::string& file, const YAML::Mark& mark) {
  if (mark.is_null()) return file;
  return file + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

[[noreturn]] inline void throw_at(const std::string& file, const YAML::Mark& mark, const std::string& key,
                                  const std::string& what) {
  std::ostringstream s;
  s << location(file, mark) << ": ";
  if (!key.empty()) s << key << ": ";
  s << what;
  throw Error(s.str());
}

// What a node holds, for "expected X, got Y": 'text', a list, a mapping, nothing.
inline std::string describe(const YAML::Node& n) {
  if (!n.IsDefined()) return "nothing";
  switch (n.Type()) {
    case YAML::NodeType::Scalar: return "'" + n.Scalar() + "'";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Map: return "a mapping";
    default: return "nothing";
  }
}

}  // namespace circlecal::io_detail
