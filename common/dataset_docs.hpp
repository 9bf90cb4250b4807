// Units and one-line descriptions of every dataset of the pipeline's files (docs/DESIGN.md §2,
// "Self-describing outputs"), next to the paths of layout.hpp. common/h5 attaches them as the
// dataset attributes `units` and `description` when a dataset is created in a file whose
// schema is one of the four pipeline schemas, and refuses to create a dataset that has no
// entry here: no output dataset can be written undocumented.
#pragma once
#include <string>

namespace vc::docs {

/// Units ("1": a pure number, count, index or label) and description of one dataset.
struct DatasetDoc {
  std::string units, description;
};

/// True for the schemas whose datasets must be documented (samples, fields, closures, profile).
bool documented_schema(const std::string& schema);
/// The entry of `path` in a file of `schema`; false if the table has none.
bool lookup(const std::string& schema, const std::string& path, DatasetDoc& out);

/// Attribute names on every documented dataset.
inline constexpr const char* attr_units = "units";
inline constexpr const char* attr_description = "description";

}  // namespace vc::docs
