#pragma once
// The one way a YAML reader of ours (run configs, target files, camera files) reports a
// mistake: "FILE:LINE:COL: KEY: what" (line and column 1-based, left out when yaml-cpp has
// no mark). Private to the library.

#include <circlecal/error.hpp>

#include <yaml-cpp/yaml.h>

#include <sstream>
#include <string>

namespace circlecal::io_detail {

[[noreturn]] inline void throw_at(const std::string& file, const YAML::Mark& mark, const std::string& key,
                                  const std::string& what) {
  std::ostringstream s;
  s << file;
  if (!mark.is_null()) s << ':' << mark.line + 1 << ':' << mark.column + 1;
  s << ": ";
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
