# The hardware-in-loop soak harness (issue #9; docs/hil-soak.md). Run it as tests/hil/soak.
add_executable(echosight-hil-soak soak_main.cpp soak_report.cpp soak_plot.cpp rig_process.cpp
                                  rig_bus.cpp)
target_include_directories(echosight-hil-soak PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(echosight-hil-soak PRIVATE echosight_core CLI11::CLI11)
add_dependencies(echosight-hil-soak echosightd echosight-headset echosight-bridge-sim
                 echosight-sim-video)
