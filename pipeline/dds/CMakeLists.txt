# DDS output to the glasses (issue #5; docs/dds.md): the idl/ types compiled by Cyclone's idlc,
# the thin C++ layer and publisher stage (echosight_dds), and the glasses-side reference
# subscriber echosight-headset. Debian 12: cyclonedds-dev 0.10.2 (C API), cyclonedds-tools (idlc).
find_package(CycloneDDS REQUIRED)

# idlc output lands in the build tree; the generated C is compiled without our -Werror flags'
# opinions about generated code.
idlc_generate(TARGET echosight_idl
              FILES ${CMAKE_SOURCE_DIR}/idl/ros2_types.idl ${CMAKE_SOURCE_DIR}/idl/echosight.idl
              INCLUDES ${CMAKE_SOURCE_DIR}/idl
              DEFAULT_EXTENSIBILITY final)

# The generated C compiled once, into its own library.
add_library(echosight_types STATIC)
target_link_libraries(echosight_types PRIVATE echosight_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(echosight_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

# Where Debian's Cyclone keeps the DDS Security plugins (not on the loader's default path).
find_path(ECHOSIGHT_DDS_SECURITY_PLUGIN_DIR libdds_security_auth.so
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}
                /usr/lib/x86_64-linux-gnu/libddsc0debian
          DOC "folder of libdds_security_{auth,crypto,ac}.so")

add_library(echosight_dds STATIC dds_publisher_stage.cpp dds_output.cpp dds_security.cpp
                                 headset/frame_trace_join.cpp)
target_include_directories(echosight_dds PUBLIC ${CMAKE_SOURCE_DIR}/pipeline)
target_link_libraries(echosight_dds PUBLIC echosight_core echosight_types)
target_compile_definitions(echosight_dds PRIVATE
                           ECHOSIGHT_DDS_SECURITY_PLUGIN_DIR="${ECHOSIGHT_DDS_SECURITY_PLUGIN_DIR}")

add_executable(echosight-headset headset/headset_main.cpp headset/headset_scene.cpp
                                 headset/headset_render.cpp headset/latency_stats.cpp)
target_link_libraries(echosight-headset PRIVATE echosight_dds CLI11::CLI11)

# The repo's Cyclone profiles, for tests (CYCLONEDDS_URI) and for installation.
set(ECHOSIGHT_DDS_LOOPBACK_PROFILE ${CMAKE_CURRENT_SOURCE_DIR}/profiles/loopback.xml
    CACHE INTERNAL "Cyclone DDS loopback profile used by tests")
install(TARGETS echosight-headset RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
find_package(OpenCV QUIET COMPONENTS highgui)
if(OpenCV_highgui_FOUND OR TARGET opencv_highgui)
  target_link_libraries(echosight-headset PRIVATE opencv_highgui)
  target_compile_definitions(echosight-headset PRIVATE ECHOSIGHT_HEADSET_WINDOW=1)
endif()
# Next to echosightd in the build tree.
set_target_properties(echosight-headset PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
