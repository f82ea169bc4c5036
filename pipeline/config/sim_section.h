#pragma once
// Reads the [sim] table of the config into SimConfig (keys documented in docs/config.md).
#include "pipeline/config/config_reader.h"
#include "pipeline/sim/sim_config.h"

namespace echosight {
void read_sim_section(ConfigReader& r, SimConfig* sim);
}
