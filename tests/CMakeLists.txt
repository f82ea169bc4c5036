find_package(GTest REQUIRED)
include(GoogleTest)

option(ECHOSIGHT_SANITIZER_RUN "Sanitizer build: tests use shorter scans" OFF)
include(${CMAKE_SOURCE_DIR}/cmake/EchosightTests.cmake)  # echosight_discover_tests
# The files of tests/unit/ that hold the ThreadSanitizer suite's tests.
set(ECHOSIGHT_TSAN_UNIT_TESTS spsc_ring_test.cpp synchronizer_test.cpp end_to_end_test.cpp
    rtde_pose_source_test.cpp rtde_protocol_test.cpp can_faults_test.cpp
    can_triggered_frames_test.cpp voxel_hash_test.cpp frame_render_ahead_test.cpp
    status_channels_test.cpp record_pipeline_test.cpp calib_health_test.cpp)
# Where the tests find the real recordings (PLUS test data) shared with this project.
# A clone next to shared/ finds it there; a clone elsewhere on this rig uses /work/shared.
set(_es_data "${CMAKE_SOURCE_DIR}/../shared/data")
if(NOT EXISTS "${_es_data}/plus" AND EXISTS "/work/shared/data/plus")
  set(_es_data "/work/shared/data")
endif()
set(ECHOSIGHT_DATA_DIR "${_es_data}" CACHE PATH "Folder holding plus/*.mha")

set(ECHOSIGHT_TEST_DEFS
  ECHOSIGHT_DATA_DIR="${ECHOSIGHT_DATA_DIR}"
  ECHOSIGHT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  ECHOSIGHTD_PATH="$<TARGET_FILE:echosightd>"
  ECHOSIGHT_BRIDGE_SIM_PATH="$<TARGET_FILE:echosight-bridge-sim>"
  ECHOSIGHT_SIM_VIDEO_PATH="$<TARGET_FILE:echosight-sim-video>"
  ECHOSIGHT_SANITIZER_RUN=$<BOOL:${ECHOSIGHT_SANITIZER_RUN}>
  ECHOSIGHT_PLUGIN_BUILD_DIR="${ECHOSIGHT_PLUGIN_BUILD_DIR}"
  ECHOSIGHT_PLUGIN_INSTALL_DIR="${ECHOSIGHT_PLUGIN_INSTALL_DIR}")

file(GLOB ECHOSIGHT_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
# ThreadSanitizer runs only the threaded tests (scripts/test's tsan_tests, which checks that
# each of its names is found), so its build compiles only the files that hold them and none of
# the programs the other tests start.
set(ECHOSIGHT_TSAN_ONLY OFF)
if(ECHOSIGHT_SANITIZE STREQUAL "thread")
  set(ECHOSIGHT_TSAN_ONLY ON)
  list(TRANSFORM ECHOSIGHT_TSAN_UNIT_TESTS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/unit/
       OUTPUT_VARIABLE ECHOSIGHT_UNIT_TESTS)
endif()
add_executable(echosight_tests ${ECHOSIGHT_UNIT_TESTS})
target_include_directories(echosight_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(echosight_tests PRIVATE echosight_core echosight_record GTest::gtest
                                              GTest::gtest_main)
if(NOT ECHOSIGHT_TSAN_ONLY)
  # The OpenIGTLink server's test builds it as echosightd does (pipeline/apps/igtl_output.h).
  target_link_libraries(echosight_tests PRIVATE echosight_outputs)
endif()
target_compile_definitions(echosight_tests PRIVATE ${ECHOSIGHT_TEST_DEFS})
# The sanitizer suites build the test programs and the two long-running programs (the daemon,
# the headset), not the offline tools and simulators: the tests that start those run in the
# plain suite only (scripts/test).
if(NOT ECHOSIGHT_SANITIZER_RUN)
  add_dependencies(echosight_tests echosightd echosight-bridge-sim echosight-sim-video
                   echosight-calibrate)
elseif(NOT ECHOSIGHT_TSAN_ONLY)
  add_dependencies(echosight_tests echosightd)
endif()
echosight_discover_tests(echosight_tests TIMEOUT 900)

# The no-allocation proof interposes malloc / operator new, which the sanitizers' own
# allocators forbid, so it is built only in plain builds.
if(NOT ECHOSIGHT_SANITIZE)
  add_executable(echosight_alloc_test alloc/no_allocation_test.cpp alloc/counting_allocator.cpp
                 alloc/dds_no_allocation_test.cpp alloc/bounded_reads_test.cpp
                 alloc/sim_water_no_allocation_test.cpp)
  target_include_directories(echosight_alloc_test PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(echosight_alloc_test PRIVATE echosight_core echosight_outputs
                                                      GTest::gtest GTest::gtest_main)
  target_compile_definitions(echosight_alloc_test PRIVATE ${ECHOSIGHT_TEST_DEFS}
                             ECHOSIGHT_DDS_PROFILE="${ECHOSIGHT_DDS_LOOPBACK_PROFILE}")
  echosight_discover_tests(echosight_alloc_test TIMEOUT 900)
endif()
add_subdirectory(dds)  # DDS, headset, watchdog, systemd unit tests (issue #5)
add_subdirectory(hil)  # the hardware-in-loop soak harness, tests/hil/soak (issue #9)
add_subdirectory(completion)  # multi-view completion (issue #7)
if(NOT ECHOSIGHT_TSAN_ONLY)
  add_subdirectory(fuzz)  # a fuzz target per reader, and the corpus regression pass (issue #27)
endif()

# The layer table (cmake/layers.txt): every quoted include follows it, and the picture in
# docs/architecture.md is the one the table draws.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Layers.IncludesFollowTheTable
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/check-layers)
add_test(NAME Layers.ArchitecturePictureIsCurrent
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/check-layers --check-docs)
add_test(NAME Layers.CheckerNamesEveryViolation
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers_test.sh
                 ${CMAKE_SOURCE_DIR}/scripts/check-layers)
