// Provenance and schema of every file the pipeline writes (docs/DESIGN.md §2).
#pragma once
#include <string>

#include "h5.hpp"

namespace vc {

/// git describe of the source tree the tools were built from (set by the Makefile).
std::string git_version();

/// Writes root attributes schema, writer ("tool <git version>") and scene (resolved TOML).
void write_provenance(h5::File& f, const std::string& schema, const std::string& tool,
                      const std::string& scene_toml);

/// Throws a one-line vc::Error naming the file if its schema attribute is not `expected`.
void require_schema(const h5::File& f, const std::string& expected);

}  // namespace vc
