#pragma once
// Reads the [sim] table of the config into SimConfig (keys documented in docs/config.md).
#include "config/config_reader.h"
#include "sim/sim_config.h"

namespace echosight {
void read_sim_section(ConfigReader& r, SimConfig* sim);
}
