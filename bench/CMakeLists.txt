# Benchmarks: see bench/README.md. Google Benchmark is required for the kernel benches; PCL
# (common, filters) and OctoMap only add anchors and are skipped with a message when missing.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(WARNING "bench: Google Benchmark not found (libbenchmark-dev): bench/ is not built")
  return()
endif()

add_library(echosight_bench_common STATIC bench_common.cpp fan_frames.cpp scan_points.cpp
                                         scan_rays.cpp)
target_link_libraries(echosight_bench_common PUBLIC echosight_core)
target_include_directories(echosight_bench_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(echosight_bench_common PRIVATE ECHOSIGHT_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

add_executable(echosight_bench_echo echo_bench.cpp)
target_link_libraries(echosight_bench_echo PRIVATE echosight_bench_common benchmark::benchmark)

add_executable(echosight_bench_voxel voxel_bench.cpp)
target_link_libraries(echosight_bench_voxel PRIVATE echosight_bench_common benchmark::benchmark)

# The evidence map's carving (issue #22); OctoMap, when found below, adds its anchors.
add_executable(echosight_bench_carve carve_bench.cpp)
target_link_libraries(echosight_bench_carve PRIVATE echosight_bench_common benchmark::benchmark)

find_package(PCL 1.10 QUIET COMPONENTS common filters)
if(PCL_FOUND)
  message(STATUS "bench: PCL ${PCL_VERSION} found: pcl_voxelgrid anchor on")
  add_library(echosight_bench_pcl STATIC voxel_anchor_pcl.cpp)
  target_include_directories(echosight_bench_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(echosight_bench_pcl PRIVATE ${PCL_DEFINITIONS})
  target_link_libraries(echosight_bench_pcl PRIVATE echosight_core benchmark::benchmark ${PCL_LIBRARIES})
  target_include_directories(echosight_bench_pcl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(echosight_bench_voxel PRIVATE echosight_bench_pcl)
  target_compile_definitions(echosight_bench_voxel PRIVATE ECHOSIGHT_BENCH_HAVE_PCL)
else()
  message(STATUS "bench: PCL (common, filters) not found: no pcl_voxelgrid anchor")
endif()

find_package(octomap QUIET)
if(octomap_FOUND)
  message(STATUS "bench: OctoMap ${octomap_VERSION} found: octomap anchor on")
  add_library(echosight_bench_octomap STATIC voxel_anchor_octomap.cpp)
  target_include_directories(echosight_bench_octomap SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(echosight_bench_octomap PRIVATE echosight_core benchmark::benchmark
                                                        ${OCTOMAP_LIBRARIES})
  target_include_directories(echosight_bench_octomap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(echosight_bench_voxel PRIVATE echosight_bench_octomap)
  target_compile_definitions(echosight_bench_voxel PRIVATE ECHOSIGHT_BENCH_HAVE_OCTOMAP)
  add_library(echosight_bench_carve_octomap STATIC carve_anchor_octomap.cpp)
  target_include_directories(echosight_bench_carve_octomap SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(echosight_bench_carve_octomap PRIVATE echosight_bench_common
                                                              ${OCTOMAP_LIBRARIES})
  target_link_libraries(echosight_bench_carve PRIVATE echosight_bench_carve_octomap)
  target_compile_definitions(echosight_bench_carve PRIVATE ECHOSIGHT_BENCH_HAVE_OCTOMAP)
else()
  message(STATUS "bench: OctoMap not found: no octomap anchors (voxel, carve)")
endif()

add_executable(echosight_bench_e2e e2e_latency.cpp)
target_link_libraries(echosight_bench_e2e PRIVATE echosight_bench_common echosight_cli)

add_executable(echosight_bench_report report.cpp)

# The CAN bridge's host side (docs/can-protocol.md).
add_executable(echosight_bench_can can_bench.cpp)
target_link_libraries(echosight_bench_can PRIVATE echosight_bench_common)

# A diagnostic of the PointNet kernel's zero-skipping (docs/benchmarks.md): no anchor, no JSON.
add_executable(echosight_seg_tile_density seg_tile_density.cpp)
target_link_libraries(echosight_seg_tile_density PRIVATE echosight_inference)

# `ninja echosight_bench` builds everything bench/run runs.
add_custom_target(echosight_bench DEPENDS echosight_bench_echo echosight_bench_voxel
                                          echosight_bench_carve
                                          echosight_bench_e2e echosight_bench_report
                                          echosight_bench_can echosight_seg_tile_density)

# PointNet segmentation (issue #6): needs libtorch for the anchor (inference/CMakeLists.txt).
if(TARGET echosight_training)
  add_executable(echosight_bench_seg seg_bench.cpp)
  target_link_libraries(echosight_bench_seg PRIVATE echosight_bench_common echosight_training
                                            echosight_worker)
  add_dependencies(echosight_bench echosight_bench_seg)
  # Multi-view completion (issue #7): the generator's kernel against libtorch, the cycle.
  add_executable(echosight_bench_completion completion_bench.cpp)
  target_link_libraries(echosight_bench_completion PRIVATE echosight_bench_common
                                                           echosight_training)
  add_dependencies(echosight_bench echosight_bench_completion)
else()
  message(STATUS "bench: libtorch not found: no echosight_bench_seg, echosight_bench_completion")
endif()

# DDS publish-to-receive latency against ddsperf (issue #5; needs cyclonedds-tools for ddsperf).
add_executable(echosight_bench_dds dds_latency.cpp)
target_link_libraries(echosight_bench_dds PRIVATE echosight_bench_common echosight_dds echosight_cli)
target_compile_definitions(echosight_bench_dds PRIVATE ECHOSIGHT_DDS_PROFILE="${ECHOSIGHT_DDS_LOOPBACK_PROFILE}")
add_dependencies(echosight_bench echosight_bench_dds)
