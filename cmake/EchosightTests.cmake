# echosight_discover_tests(TARGET TIMEOUT SECONDS): registers a GoogleTest program's tests with
# ctest (docs/testing.md): one ctest test per GoogleTest suite, named Suite.*, that runs the
# program with --gtest_filter=Suite.*.
#
# Why per suite: every test process used to map ~250 shared libraries (OpenCV's image and video
# I/O bring GDAL, FFmpeg, GStreamer ...), about 0.2 s per process in the plain build and 0.4 s
# under ASan; per suite, the ~450 tests of a suite run start ~120 processes instead. (Since then
# those two libraries live behind a plugin, pipeline/imageio/opencv_io.h, and a test program
# maps 25-40.) The names
# still match the suites' regexes scripts/test gives ctest (-R / -E on "^Suite\."); a test a
# sanitizer suite must leave out skips itself there (GTEST_SKIP under ECHOSIGHT_SANITIZER_RUN).
# One test: run its program with --gtest_filter=Suite.Test. The suites are listed when ctest
# starts (the program's --gtest_list_tests), so a test added or removed needs no CMake run.
# -DECHOSIGHT_CTEST_PER_TEST=ON registers every test on its own instead (gtest_discover_tests).
option(ECHOSIGHT_CTEST_PER_TEST "one ctest test per GoogleTest test (default: per suite)" OFF)
function(echosight_discover_tests target)
  cmake_parse_arguments(ARG "" "TIMEOUT" "" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 900)
  endif()
  if(ECHOSIGHT_CTEST_PER_TEST)
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT ${ARG_TIMEOUT})
    return()
  endif()
  set(script ${CMAKE_CURRENT_BINARY_DIR}/${target}_suites.cmake)
  # A suite runs all its tests in one process: its timeout is the sum a suite may need.
  math(EXPR suite_timeout "${ARG_TIMEOUT} * 2")
  file(GENERATE OUTPUT ${script} CONTENT "
execute_process(COMMAND \"$<TARGET_FILE:${target}>\" --gtest_list_tests
                OUTPUT_VARIABLE listing RESULT_VARIABLE rc TIMEOUT 120)
if(NOT rc EQUAL 0)
  add_test(${target}.NOT_LISTED \"$<TARGET_FILE:${target}>\" --gtest_list_tests)
  return()
endif()
string(REPLACE \"\\n\" \";\" lines \"\${listing}\")
foreach(line IN LISTS lines)
  if(line MATCHES \"^([^ #][^ ]*)\\\\.( |$)\")
    set(suite \"\${CMAKE_MATCH_1}\")
    add_test(\"\${suite}.*\" \"$<TARGET_FILE:${target}>\" \"--gtest_filter=\${suite}.*\")
    set_tests_properties(\"\${suite}.*\" PROPERTIES TIMEOUT ${suite_timeout}
                         WORKING_DIRECTORY \"${CMAKE_CURRENT_BINARY_DIR}\")
  endif()
endforeach()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
endfunction()
