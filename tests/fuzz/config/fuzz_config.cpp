// Fuzz target of the configuration loader: YAML text -> Config through load_config_from_string,
// the function safetrackd's load_config hands the file's text to (after reading it; the fuzzer
// writes no file). Relative paths in the text resolve against the repository's config/ folder,
// so the shipped configs (the seed corpus) load as they do in safetrackd; path keys are only
// checked with stat(), nothing is opened.
//
// Properties: no crash, hang, leak or undefined behaviour; every error names a key or says what
// is wrong; a loaded config's effective YAML (the start-up log's text, effective_config_yaml)
// loads again to the same effective YAML, as config.hpp promises.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_check.hpp"
#include "safetrack/daemon/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace d = safetrack::daemon;
  const std::string_view yaml(reinterpret_cast<const char*>(data), size);
  const auto config = d::load_config_from_string(yaml, SAFETRACK_FUZZ_CONFIG_DIR, "fuzz.yaml");
  if (!config) {
    SAFETRACK_FUZZ_CHECK(!config.error().empty());
    for (const d::ConfigError& e : config.error()) {
      SAFETRACK_FUZZ_CHECK(!e.message.empty());
      (void)e.to_string();
    }
    return 0;
  }
  (void)d::assumptions(*config);
  const std::string effective = d::effective_config_yaml(*config);
  const auto again = d::load_config_from_string(effective, SAFETRACK_FUZZ_CONFIG_DIR, "again.yaml");
  SAFETRACK_FUZZ_CHECK(again.has_value());
  SAFETRACK_FUZZ_CHECK(d::effective_config_yaml(*again) == effective);
  return 0;
}
