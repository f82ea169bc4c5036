# DDS tests (issue #5): the daemon and echosight-headset as separate processes on loopback, the
# render check, the headset's result topics and its window (under Xvfb), DDS Security, the
# watchdog and the systemd unit. Every test process points CYCLONEDDS_URI at
# pipeline/dds/profiles/loopback.xml itself and uses its own domain id.
file(GLOB ECHOSIGHT_DDS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(ECHOSIGHT_TSAN_ONLY)  # tests/CMakeLists.txt: only the threaded publisher's tests
  set(ECHOSIGHT_DDS_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/dds_publisher_threads_test.cpp
      ${CMAKE_CURRENT_SOURCE_DIR}/child_process.cpp)
endif()
add_executable(echosight_dds_tests ${ECHOSIGHT_DDS_TESTS})
target_include_directories(echosight_dds_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(echosight_dds_tests PRIVATE echosight_core echosight_outputs echosight_service echosight_headset GTest::gtest GTest::gtest_main)
target_compile_definitions(echosight_dds_tests PRIVATE ${ECHOSIGHT_TEST_DEFS}
  ECHOSIGHT_HEADSET_PATH="$<TARGET_FILE:echosight-headset>"
  ECHOSIGHT_DDS_PROFILE="${ECHOSIGHT_DDS_LOOPBACK_PROFILE}"
  ECHOSIGHT_BINARY_DIR="${CMAKE_BINARY_DIR}")
# The install test installs every installable target.
if(NOT ECHOSIGHT_SANITIZER_RUN)
  add_dependencies(echosight_dds_tests echosightd echosight-headset echosight-ur-sim)
elseif(NOT ECHOSIGHT_TSAN_ONLY)  # tests/CMakeLists.txt: the sanitizers build no tools
  add_dependencies(echosight_dds_tests echosightd echosight-headset)
endif()
echosight_discover_tests(echosight_dds_tests TIMEOUT 300)
# HeadsetWindow runs echosight-headset --window on an Xvfb display it starts itself
# (headset_window_test.cpp); where Xvfb is not installed it skips with the reason (GTEST_SKIP),
# and ctest reports it as skipped rather than passed.
set(ECHOSIGHT_HEADSET_WINDOW_SKIP ${CMAKE_CURRENT_BINARY_DIR}/headset_window_skip.cmake)
file(WRITE ${ECHOSIGHT_HEADSET_WINDOW_SKIP}
     # (ctest ignores properties of a test it does not have: the suite unlisted, per-test mode)
     "set_tests_properties(\"HeadsetWindow.*\" PROPERTIES SKIP_REGULAR_EXPRESSION \"\\\\[  SKIPPED \\\\]\")\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${ECHOSIGHT_HEADSET_WINDOW_SKIP})
