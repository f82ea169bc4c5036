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

echosight_layer_library(dds)
target_link_libraries(echosight_dds PUBLIC echosight_types)
target_compile_definitions(echosight_dds PRIVATE
                           ECHOSIGHT_DDS_SECURITY_PLUGIN_DIR="${ECHOSIGHT_DDS_SECURITY_PLUGIN_DIR}")
# The glasses side's library (pipeline/headset): scene assembly, rendering, latency and trace
# joins; echosight-headset (pipeline/apps) is its main.
echosight_layer_library(headset)
target_link_libraries(echosight_headset PUBLIC opencv_core opencv_imgproc)
target_include_directories(echosight_headset SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

# The repo's Cyclone profiles, for tests (CYCLONEDDS_URI) and for installation.
set(ECHOSIGHT_DDS_LOOPBACK_PROFILE ${CMAKE_CURRENT_SOURCE_DIR}/profiles/loopback.xml
    CACHE INTERNAL "Cyclone DDS loopback profile used by tests")
# The repo's Cyclone profiles are installed by cmake/EchosightPackaging.cmake.
