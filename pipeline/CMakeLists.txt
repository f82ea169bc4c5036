# pipeline/: the acquisition layers (runtime .. graph), DDS, systemd glue, the headset's
# library, the simulator, the tools and evaluation, and pipeline/apps (every application of the
# scanning computer and the headset). Layers and what each may use: cmake/layers.txt.

echosight_layer_library(runtime)
target_compile_definitions(echosight_runtime PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(echosight_runtime PUBLIC Eigen3::Eigen Threads::Threads)
echosight_layer_library(cli)
target_link_libraries(echosight_cli PRIVATE CLI11::CLI11)
echosight_layer_library(geometry)
target_link_libraries(echosight_geometry PUBLIC Eigen3::Eigen)
# MCAP recordings: zstd-compressed chunks (Debian libzstd-dev).
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
echosight_layer_library(mcap)
target_link_libraries(echosight_mcap PUBLIC PkgConfig::ZSTD ZLIB::ZLIB)
# OpenCV's image and video I/O behind a plugin (pipeline/imageio/opencv_io.h): the layer's
# library holds the loader, echosight_opencv_io the plugin, the only target that links
# opencv_imgcodecs and opencv_videoio. Every program finds it in its build tree's lib/echosight,
# or installed in <prefix>/${CMAKE_INSTALL_LIBDIR}/echosight beside <prefix>/${CMAKE_INSTALL_BINDIR}
# (ECHOSIGHT_PLUGIN_BUILD_DIR and ECHOSIGHT_PLUGIN_INSTALL_DIR: the top CMakeLists.txt).
file(RELATIVE_PATH _es_plugin_reldir /p/${CMAKE_INSTALL_BINDIR} /p/${ECHOSIGHT_PLUGIN_INSTALL_DIR})
add_library(echosight_opencv_io MODULE ${ECHOSIGHT_LAYER_opencv_io_plugin_SOURCES})
target_include_directories(echosight_opencv_io PRIVATE ${CMAKE_SOURCE_DIR})
target_include_directories(echosight_opencv_io SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(echosight_opencv_io PRIVATE opencv_core opencv_imgcodecs opencv_videoio)
set_target_properties(echosight_opencv_io PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ECHOSIGHT_PLUGIN_BUILD_DIR}
                      OUTPUT_NAME echosight_opencv_io PREFIX lib)
install(TARGETS echosight_opencv_io LIBRARY DESTINATION ${ECHOSIGHT_PLUGIN_INSTALL_DIR})
echosight_layer_library(imageio)
target_link_libraries(echosight_imageio PUBLIC opencv_core ${CMAKE_DL_LIBS})
target_include_directories(echosight_imageio SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(echosight_imageio PRIVATE
  ECHOSIGHT_BUILD_PLUGIN_DIR="${ECHOSIGHT_PLUGIN_BUILD_DIR}"
  ECHOSIGHT_PLUGIN_RELDIR="${_es_plugin_reldir}")
# Whatever links the loader gets the plugin built with it (the sanitizer suites build only
# their test programs).
add_dependencies(echosight_imageio echosight_opencv_io)
echosight_layer_library(messages)
echosight_layer_library(params)
echosight_layer_library(echo)
echosight_layer_library(voxel)
echosight_layer_library(output)
echosight_layer_library(record)
# OpenIGTLink to 3D Slicer (Debian libopenigtlink-dev).
find_package(OpenIGTLink REQUIRED NO_MODULE)
echosight_layer_library(health)
echosight_layer_library(igtl)
target_include_directories(echosight_igtl SYSTEM PUBLIC ${OpenIGTLink_INCLUDE_DIRS})
target_link_directories(echosight_igtl PUBLIC ${OpenIGTLink_LIBRARY_DIRS})
target_link_libraries(echosight_igtl PUBLIC OpenIGTLink)
echosight_layer_library(sources)
target_link_libraries(echosight_sources PUBLIC opencv_core opencv_imgproc ZLIB::ZLIB)
target_include_directories(echosight_sources SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
echosight_layer_library(sim)
echosight_inline_under_sanitizers(echosight_sim)
echosight_layer_library(stages)
echosight_layer_library(config)
target_link_libraries(echosight_config PUBLIC PkgConfig::TOMLPP)
# Where an empty inference.weights finds the shipped weights in a build tree (config.cpp:
# shipped_weights; installed binaries look in ../share/echosight/weights first).
target_compile_definitions(echosight_config PRIVATE
  ECHOSIGHT_SOURCE_WEIGHTS_DIR="${CMAKE_SOURCE_DIR}/inference/weights")
echosight_layer_library(graph)
echosight_layer_library(tools)
echosight_layer_library(eval)
echosight_layer_library(calib)
echosight_inline_under_sanitizers(echosight_calib)

add_subdirectory(dds)      # DDS to the glasses (docs/dds.md): types, publisher, headset library
add_subdirectory(service)  # sd_notify READY / WATCHDOG (docs/operations.md)

# The applications' shared composition: the sources a config names, the run's output files.
echosight_layer_library(compose)

# What echosightd adds to the graph (DDS publisher, budgeted worker); needs inference/'s worker.
echosight_layer_library(outputs)

# What the tests and benchmarks link: every acquisition-side layer.
add_library(echosight_core INTERFACE)
target_link_libraries(echosight_core INTERFACE echosight_compose echosight_tools echosight_eval
                                               echosight_calib echosight_bridge_sim
                                               echosight_bridge_fuzz)

# --- applications (pipeline/apps) ---
add_executable(echosightd apps/echosightd_main.cpp)
target_link_libraries(echosightd PRIVATE echosight_compose echosight_outputs echosight_tools
                                         echosight_service echosight_cli)
# The UR RTDE robot simulator (docs/ur-rtde.md).
add_executable(echosight-ur-sim apps/ur_sim_main.cpp)
target_link_libraries(echosight-ur-sim PRIVATE echosight_compose echosight_cli)
# The simulated scanner's video output on a pipe (docs/simulator.md, "Video output").
add_executable(echosight-sim-video apps/sim_video_main.cpp)
target_link_libraries(echosight-sim-video PRIVATE echosight_tools echosight_config echosight_cli)
install(TARGETS echosightd echosight-ur-sim echosight-sim-video RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# At the top of the build tree, where the README's commands, the tests and the tools find them.
set_target_properties(echosightd echosight-ur-sim echosight-sim-video PROPERTIES
                      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# The glasses-side reference subscriber (docs/dds.md).
add_executable(echosight-headset apps/headset_main.cpp)
target_link_libraries(echosight-headset PRIVATE echosight_headset echosight_cli)
install(TARGETS echosight-headset RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
find_package(OpenCV QUIET COMPONENTS highgui)
if(OpenCV_highgui_FOUND OR TARGET opencv_highgui)
  target_link_libraries(echosight-headset PRIVATE opencv_highgui)
  target_compile_definitions(echosight-headset PRIVATE ECHOSIGHT_HEADSET_WINDOW=1)
endif()
# Next to echosightd in the build tree.
set_target_properties(echosight-headset PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# Evaluation tools (issue 3): the accuracy benchmark and the temporal calibration; scenes in
# pipeline/eval/scenes.
add_executable(echosight-accuracy apps/accuracy_main.cpp)
target_link_libraries(echosight-accuracy PRIVATE echosight_eval echosight_cli)
target_compile_definitions(echosight-accuracy PRIVATE
  ECHOSIGHT_SCENES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/eval/scenes")
add_dependencies(echosight-accuracy echosightd)
install(TARGETS echosight-accuracy RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Next to echosightd, which the benchmark runs (it looks beside itself by default).
set_target_properties(echosight-accuracy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_executable(echosight-temporal-calib apps/temporal_calib_main.cpp)
target_link_libraries(echosight-temporal-calib PRIVATE echosight_eval echosight_cli)
set_target_properties(echosight-temporal-calib PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
install(TARGETS echosight-temporal-calib RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# PLUS's two-file form from a one-file recording (docs/file-formats.md).
add_executable(echosight-mha-split apps/mha_split_main.cpp)
target_link_libraries(echosight-mha-split PRIVATE echosight_tools echosight_cli)
set_target_properties(echosight-mha-split PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
install(TARGETS echosight-mha-split RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Calibration from the scan itself (issue #25, docs/calibration.md): time offset, hand-eye and
# image scale on any configured source.
add_executable(echosight-calibrate apps/calibrate_main.cpp)
target_link_libraries(echosight-calibrate PRIVATE echosight_compose echosight_calib echosight_cli)
set_target_properties(echosight-calibrate PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
install(TARGETS echosight-calibrate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
