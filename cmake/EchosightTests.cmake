# echosight_discover_tests(TARGET TIMEOUT SECONDS): registers a GoogleTest program's tests with
# ctest (docs/testing.md): one ctest test per GoogleTest suite, named Suite.*, that runs the
# program with --gtest_filter=Suite.*.
#
# Why per suite: every test process maps ~250 shared libraries (OpenCV's image and video I/O
# bring GDAL, FFmpeg, GStreamer ...), about 0.2 s per process in the plain build and 0.4 s
# under ASan; per suite, the ~450 tests of a suite run start ~120 processes instead. The names
# still match the suites' regexes scripts/test gives ctest (-R / -E on "^Suite\."); a test a
# sanitizer suite must leave out skips itself there (GTEST_SKIP under ECHOSIGHT_SANITIZER_RUN).
# One test: run its program with --gtest_filter=Suite.Test. The suites are listed when ctest
# starts (the program's --gtest_list_tests), so a test added or removed needs no CMake run.
# -DECHOSIGHT_CTEST_PER_TEST=ON registers every test on its own instead (gtest_discover_tests).
option(ECHOSIGHT_CTEST_PER_TEST "one ctest test per GoogleTest test (default: per suite)" OFF)
# The longest suites start first (ctest's COST, highest first), so that at `ctest -j2` a long
# suite does not start near the end and leave the other core idle while it runs: on a clean
# clone ctest has no timings of its own yet and runs the tests in the order they are listed
# (in one CI run, 2026-12-25, TrainSmoke (28 s) started 20th from last in the plain suite, and
# ObjectOutputs 2nd from last under ASan). Seconds, from that run's logs (plain; under the
# sanitizers, ASan/UBSan's): only the order they give matters, so rough and stale figures are
# harmless. A suite not listed costs 0 and runs after these, in listed order.
set(ECHOSIGHT_SUITE_COSTS
    "Quick/AccuracyScenes=72" "RecordDaemon=46" "SegmentationWorkerDaemon=37"
    "SimChangingScene=33" "NoAllocation=31" "TrainSmoke=28" "DaemonCli=28" "Install=21"
    "SegmentationDds=19" "EndToEnd=17" "SurfaceCalib=15" "DdsSecurity=14" "ToolSignals=14"
    "KernelParity=12" "CheckpointDaemon=11" "ScanEval=10" "FileSources=9" "SimEffects=8")
if(ECHOSIGHT_SANITIZER_RUN)
  set(ECHOSIGHT_SUITE_COSTS
      "Quick/AccuracyScenes=72" "RecordDaemon=66" "DaemonCli=55" "SegmentationWorkerDaemon=54"
      "SurfaceCalib=49" "SegmentationDds=41" "ObjectOutputs=40" "SimEffects=36"
      "DdsSecurity=23" "IgtlServer=21" "RecordPipeline=21" "FileSources=20"
      "CalibHealthPipeline=18" "SimMotion=18" "CheckpointDaemon=18" "SimWater=17" "SimBvh=17"
      "ShippedSegWeights=15" "SimScene=15" "SimScreenGrab=12" "DdsPublisherThreads=11"
      "ShippedCompletionWeights=10" "SimSources=10")
endif()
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
  set(costs "")
  foreach(pair IN LISTS ECHOSIGHT_SUITE_COSTS)
    string(REPLACE "=" ";" kv "${pair}")
    list(GET kv 0 k)
    list(GET kv 1 v)
    string(APPEND costs "set(\"cost_${k}\" ${v})\n")
  endforeach()
  # A suite runs all its tests in one process: its timeout is the sum a suite may need.
  math(EXPR suite_timeout "${ARG_TIMEOUT} * 2")
  file(GENERATE OUTPUT ${script} CONTENT "${costs}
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
    if(DEFINED \"cost_\${suite}\")
      set_tests_properties(\"\${suite}.*\" PROPERTIES COST \"\${cost_\${suite}}\")
    endif()
  endif()
endforeach()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
endfunction()
