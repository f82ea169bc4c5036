// Fuzz target: PLUS device-set XML (pipeline/config/plus_config_xml.h PlusConfigXml::parse),
// then every transform looked up both ways. A std::runtime_error naming the line is the
// expected answer to a broken file.
#include <stdexcept>

#include "pipeline/config/plus_config_xml.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const echosight::PlusConfigXml x =
        echosight::PlusConfigXml::parse(echosight::fuzz::as_string(data, size), "<fuzz>");
    for (const echosight::PlusTransform& t : x.transforms()) {
      (void)x.find_transform(t.from, t.to);
      (void)x.find_transform(t.to, t.from);
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
