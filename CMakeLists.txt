cmake_minimum_required(VERSION 3.25)
project(echosight VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(ECHOSIGHT_WERROR "Treat warnings as errors" OFF)
set(ECHOSIGHT_SANITIZE "" CACHE STRING "Sanitizers: '', 'address,undefined' or 'thread'")
option(ECHOSIGHT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ECHOSIGHT_BUILD_BENCH "Build bench/ (Google Benchmark, PCL and OctoMap anchors)" ON)

add_compile_options(-Wall -Wextra)
if(ECHOSIGHT_WERROR)
  add_compile_options(-Werror)
endif()
if(ECHOSIGHT_SANITIZE)
  add_compile_options(-fsanitize=${ECHOSIGHT_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${ECHOSIGHT_SANITIZE})
  # GCC's -Wmaybe-uninitialized misfires under the sanitizers' instrumentation (libstdc++'s
  # std::regex and std::function at -O1 with ASan); the plain -Werror build keeps the warning.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(CLI11 CONFIG REQUIRED)

# The pipeline library: every stage, source, kernel and writer. The daemon, tools, tests and
# benchmarks link it. Files are picked up by glob so a new file needs no CMake edit.
file(GLOB_RECURSE ECHOSIGHT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/pipeline/*.cpp)
list(FILTER ECHOSIGHT_CORE_SOURCES EXCLUDE REGEX ".*_main\\.cpp$")
# DDS and systemd glue have their own libraries (pipeline/dds, pipeline/service): the core
# links neither Cyclone nor libsystemd.
list(FILTER ECHOSIGHT_CORE_SOURCES EXCLUDE REGEX ".*/pipeline/(dds|service)/.*")
add_library(echosight_core STATIC ${ECHOSIGHT_CORE_SOURCES})
target_include_directories(echosight_core PUBLIC ${CMAKE_SOURCE_DIR}/pipeline)
target_compile_definitions(echosight_core PUBLIC EIGEN_DONT_PARALLELIZE)
target_link_libraries(echosight_core PUBLIC Eigen3::Eigen ${OpenCV_LIBS} ZLIB::ZLIB
                                            PkgConfig::TOMLPP Threads::Threads)
target_include_directories(echosight_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

add_executable(echosightd pipeline/daemon/echosightd_main.cpp)
target_link_libraries(echosightd PRIVATE echosight_core CLI11::CLI11)
# The UR RTDE robot simulator (docs/ur-rtde.md).
add_executable(echosight-ur-sim pipeline/sources/rtde/ur_sim_main.cpp)
target_link_libraries(echosight-ur-sim PRIVATE echosight_core CLI11::CLI11)

include(GNUInstallDirs)
# DDS to the glasses: idl/ types, publisher stage, echosight-headset (issue #5; docs/dds.md).
add_subdirectory(pipeline/dds)
target_link_libraries(echosightd PRIVATE echosight_dds)
add_subdirectory(pipeline/service)  # sd_notify READY / WATCHDOG (docs/operations.md)
target_link_libraries(echosightd PRIVATE echosight_service)
# The simulated scanner's video output on a pipe (docs/simulator.md, "Video output").
add_executable(echosight-sim-video pipeline/tools/sim_video_main.cpp)
target_link_libraries(echosight-sim-video PRIVATE echosight_core CLI11::CLI11)
install(TARGETS echosightd echosight-ur-sim echosight-sim-video RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The CAN firmware bridge (docs/can-protocol.md): protocol, firmware core, host side, simulator.
add_subdirectory(firmware_bridge)

add_subdirectory(pipeline/eval)

if(ECHOSIGHT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# PointNet segmentation (issue #6): inference/CMakeLists.txt.
add_subdirectory(inference)
if(ECHOSIGHT_BUILD_TESTS)
  add_subdirectory(tests/cli)  # after every tool's directory: it tests their command lines
endif()
if(ECHOSIGHT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
include(cmake/EchosightPackaging.cmake)  # install rules + CPack .deb (docs/operations.md)
