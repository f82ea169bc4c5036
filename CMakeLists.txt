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
# OFF: the benchmarks are configured but left out of `all`; `echosight_bench` (what bench/run
# builds) still builds them. scripts/test sets it so that they compile during the soak.
option(ECHOSIGHT_BENCH_IN_ALL "Build the benchmarks as part of all" ON)

add_compile_options(-Wall -Wextra)
if(ECHOSIGHT_WERROR)
  add_compile_options(-Werror)
endif()
option(ECHOSIGHT_FUZZ "libFuzzer build (clang): every library with coverage, tests/fuzz as fuzzers" OFF)
if(ECHOSIGHT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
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

# echosight_inline_under_sanitizers(TARGET): the Eigen-heavy libraries (the simulator, the
# kernels, the calibration fit) at -O2 with a higher inline threshold in the sanitizer builds.
# Under UBSan clang's inliner leaves Eigen's small-vector accessors (coeff, operator[]) as
# calls, at -O1 and -O2 alike: rendering took 79 % of an ASan daemon run (perf, 2026-12-24),
# most of it in those calls. Inlined, the code stays fully instrumented.
function(echosight_inline_under_sanitizers target)
  if(ECHOSIGHT_SANITIZE MATCHES "undefined" AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    target_compile_options(${target} PRIVATE -O2 "SHELL:-mllvm -inline-threshold=1000")
    # Eigen's index and size assertions (off in the shipped NDEBUG build) keep its accessors
    # too large to inline; ASan and UBSan still instrument the code, our asserts stay on.
    target_compile_definitions(${target} PRIVATE EIGEN_NO_DEBUG)
  endif()
endfunction()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(CLI11 CONFIG REQUIRED)
include(GNUInstallDirs)
# The OpenCV image / video I/O plugin (pipeline/imageio/opencv_io.h): where the build tree keeps
# it and where it installs (beside ${CMAKE_INSTALL_BINDIR}, which the installed programs look from).
set(ECHOSIGHT_PLUGIN_BUILD_DIR ${CMAKE_BINARY_DIR}/lib/echosight)
set(ECHOSIGHT_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/echosight)

# One library per layer of cmake/layers.txt (docs/architecture.md, "Layers"); includes are
# rooted at the repository ("pipeline/voxel/voxel_hash.h").
include(cmake/EchosightLayers.cmake)
add_subdirectory(firmware_bridge)  # the CAN bridge (docs/can-protocol.md)
add_subdirectory(pipeline)         # acquisition, DDS, simulator, tools, the applications
add_subdirectory(inference)        # PointNet, completion, the budgeted worker, the trainers

if(ECHOSIGHT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(${CMAKE_SOURCE_DIR}/tests/inference ${CMAKE_BINARY_DIR}/tests/inference)
  add_subdirectory(tests/cli)  # after every tool's directory: it tests their command lines
endif()
if(ECHOSIGHT_BUILD_BENCH AND ECHOSIGHT_BENCH_IN_ALL)
  add_subdirectory(bench)
elseif(ECHOSIGHT_BUILD_BENCH)
  add_subdirectory(bench EXCLUDE_FROM_ALL)
endif()
include(cmake/EchosightPackaging.cmake)  # install rules + CPack .deb (docs/operations.md)
