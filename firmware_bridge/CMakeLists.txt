# firmware_bridge/: the CAN protocol (echosight_bridge.dbc), the bridge firmware's portable core,
# the host side of the link (SocketCAN driver, decoder, pose sources, candump logs) and the
# bridge simulator. docs/can-protocol.md describes it. Layers: cmake/layers.txt.

# The portable core (protocol table, E2E, firmware core): what the MCU build compiles. Built
# here without exceptions and RTTI to keep it honest about that.
echosight_layer_library(bridge_core)
target_compile_options(echosight_bridge_core PRIVATE -fno-exceptions -fno-rtti)
# The host side of the link (the daemon's CAN pose sources), the simulator's core, and the
# decoder's fuzz entry point (its regression corpus runs in the tests).
echosight_layer_library(bridge_host)
echosight_layer_library(bridge_sim)
echosight_layer_library(bridge_fuzz)

# libFuzzer target for the decoder, where the compiler has -fsanitize=fuzzer (clang).
include(CheckCXXSourceCompiles)
set(CMAKE_REQUIRED_FLAGS "-fsanitize=fuzzer")
check_cxx_source_compiles(
  "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }"
  ECHOSIGHT_HAVE_LIBFUZZER)
unset(CMAKE_REQUIRED_FLAGS)
if(ECHOSIGHT_HAVE_LIBFUZZER)
  add_executable(echosight_can_fuzz fuzz/can_decoder_fuzz.cpp fuzz/can_fuzz_one.cpp
                 host/can_decoder.cpp host/candump_log.cpp host/socketcan.cpp
                 core/e2e.cpp core/protocol.cpp)
  target_include_directories(echosight_can_fuzz PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_options(echosight_can_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(echosight_can_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
endif()

# The bridge simulator (docs/can-protocol.md): plays the configured scan as the bridge would.
add_executable(echosight-bridge-sim apps/bridge_sim_main.cpp)
target_link_libraries(echosight-bridge-sim PRIVATE echosight_bridge_sim echosight_compose
                                                   echosight_cli)
install(TARGETS echosight-bridge-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
