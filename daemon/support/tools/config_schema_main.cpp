// safetrack_config_schema: the config parameter table, from the same serialize() members that
// load the config.
//
//   safetrack_config_schema                   print the Markdown table
//   safetrack_config_schema --check DOC       exit 1 when DOC's generated table is out of date
//   safetrack_config_schema --update DOC      rewrite DOC's generated table
//   safetrack_config_schema --validate FILE   validate a config file, print its errors or the
//                                             effective configuration and assumptions
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <string_view>

#include "safetrack/daemon/config.hpp"

namespace {

int usage() {
  std::cerr << "usage: safetrack_config_schema [--check DOC | --update DOC | --validate FILE]\n";
  return 2;
}

bool read_file(const std::string& path, std::string& text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  text = s.str();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  namespace d = safetrack::daemon;
  if (argc == 1) {
    d::print_config_schema(std::cout);
    return 0;
  }
  if (argc != 3) return usage();
  const std::string_view mode = argv[1];
  const std::string path = argv[2];

  if (mode == "--validate") {
    const auto config = d::load_config(path);
    if (!config) {
      for (const d::ConfigError& e : config.error()) std::cerr << e.to_string() << "\n";
      return 1;
    }
    std::cout << d::effective_config_yaml(*config);
    for (const std::string& a : d::assumptions(*config)) std::cout << "# assumption: " << a << "\n";
    return 0;
  }
  if (mode != "--check" && mode != "--update") return usage();

  std::string doc;
  if (!read_file(path, doc)) {
    std::cerr << path << ": cannot read\n";
    return 1;
  }
  const auto current = d::with_current_schema(doc);
  if (!current) {
    std::cerr << path << ": generated-table markers not found; expected\n  "
              << d::kSchemaBeginMarker << "\n  " << d::kSchemaEndMarker << "\n";
    return 1;
  }
  if (mode == "--check") {
    if (*current == doc) return 0;
    std::cerr << path << ": the parameter table is out of date; run\n  safetrack_config_schema "
              << "--update " << path << "\n(or: cmake --build <build dir> --target "
              << "update_config_doc)\n";
    return 1;
  }
  if (*current != doc) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << *current;
    if (!out) {
      std::cerr << path << ": cannot write\n";
      return 1;
    }
    std::cout << path << ": parameter table updated\n";
  }
  return 0;
}
