# The hardware-in-loop soak harness (issue #9; docs/hil-soak.md). Run it as tests/hil/soak.
add_executable(echosight-hil-soak soak_main.cpp soak_report.cpp soak_latency.cpp soak_plot.cpp rig_process.cpp
                                  rig_bus.cpp)
target_include_directories(echosight-hil-soak PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(echosight-hil-soak PRIVATE echosight_core echosight_cli)
add_dependencies(echosight-hil-soak echosightd echosight-headset echosight-bridge-sim
                 echosight-sim-video)
# The allocation counter the soak preloads into echosightd (alloc_count_preload.cpp). Not in
# sanitizer builds: their runtimes own malloc.
if(NOT ECHOSIGHT_SANITIZE)
  add_library(echosight_alloc_count SHARED alloc_count_preload.cpp)
  set_target_properties(echosight_alloc_count PROPERTIES UNITY_BUILD OFF)
  target_link_libraries(echosight_alloc_count PRIVATE ${CMAKE_DL_LIBS} Threads::Threads)
  add_dependencies(echosight-hil-soak echosight_alloc_count)
endif()
