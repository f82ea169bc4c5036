# Every tool's command line refuses an unknown flag and a malformed number, naming them, and
# documents itself with --help (flags_test.sh). Included from the top level after every tool's
# directory, so that the targets exist here. Each entry: target, a numeric option, then the
# arguments the tool requires (an existing path where it checks one), ';'-free.
set(_cli_tools
    "echosightd|--duration"
    "echosight-accuracy|--tau-mm"
    "echosight-ur-sim|--port"
    "echosight-temporal-calib|--max-lag"
    "echosight-calibrate|--duration"
    "echosight-mha-split|--tracker-upsample|in.mha|--video|${CMAKE_CURRENT_BINARY_DIR}/v.mha|--tracker|${CMAKE_CURRENT_BINARY_DIR}/t.mha"
    "echosight-sim-video|--latency-ms|--out|${CMAKE_CURRENT_BINARY_DIR}"
    "echosight-headset|--duration"
    "echosight-bridge-sim|--duration"
    "echosight-hil-soak|--fps|--duration|60|--out|${CMAKE_CURRENT_BINARY_DIR}|--build|${CMAKE_BINARY_DIR}|--source|${CMAKE_SOURCE_DIR}"
    "echosight-seg-dataset|--count|--out|${CMAKE_CURRENT_BINARY_DIR}"
    "echosight-eval-seg|--count|--weights|${CMAKE_SOURCE_DIR}/inference/weights/pointnet_seg_cpu.esw|--out|${CMAKE_CURRENT_BINARY_DIR}"
    "echosight-completion-dataset|--count|--out|${CMAKE_CURRENT_BINARY_DIR}"
    "echosight-eval-completion|--count|--out|${CMAKE_CURRENT_BINARY_DIR}"
    "echosight-train-seg|--epochs|--data|${CMAKE_CURRENT_BINARY_DIR}|--out|${CMAKE_CURRENT_BINARY_DIR}"
    "echosight-train-completion|--epochs|--data|${CMAKE_CURRENT_BINARY_DIR}|--out|${CMAKE_CURRENT_BINARY_DIR}")
foreach(_entry IN LISTS _cli_tools)
  string(REPLACE "|" ";" _args "${_entry}")
  list(POP_FRONT _args _target _numeric)
  if(TARGET ${_target})  # the trainers only with libtorch
    add_test(NAME Cli.${_target} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/flags_test.sh
                                         $<TARGET_FILE:${_target}> ${_numeric} ${_args})
    set_tests_properties(Cli.${_target} PROPERTIES TIMEOUT 120)
  endif()
endforeach()
