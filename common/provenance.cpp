#include "provenance.hpp"

#include "dataset_docs.hpp"
#include "layout.hpp"

#ifndef VANECELL_GIT_VERSION
#define VANECELL_GIT_VERSION "unknown"
#endif

namespace vc {

std::string git_version() { return VANECELL_GIT_VERSION; }

void write_provenance(h5::File& f, const std::string& schema, const std::string& tool,
                      const std::string& scene_toml) {
  if (docs::documented_schema(schema)) f.document_datasets(schema);
  f.set_attr("/", layout::attr_schema, schema);
  f.set_attr("/", layout::attr_writer, tool + " " + git_version());
  f.set_attr("/", layout::attr_scene, scene_toml);
}

void require_schema(const h5::File& f, const std::string& expected) {
  if (!f.has_attr("/", layout::attr_schema))
    throw Error(f.path() + ": /: no schema attribute (expected '" + expected + "')");
  std::string got = f.attr_string("/", layout::attr_schema);
  if (got != expected)
    throw Error(f.path() + ": /: schema is '" + got + "', expected '" + expected + "'");
}

}  // namespace vc
