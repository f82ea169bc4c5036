# Multi-view completion (issue #7): views, back-projection, pairs, dataset file, metrics,
# baselines, the two tools. The libtorch network's tests are in torch/ (inference/CMakeLists.txt).
file(GLOB ECHOSIGHT_COMPLETION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(echosight_completion_tests ${ECHOSIGHT_COMPLETION_TESTS})
target_link_libraries(echosight_completion_tests PRIVATE echosight_core echosight_completion GTest::gtest
                                                         GTest::gtest_main)
target_compile_definitions(
  echosight_completion_tests PRIVATE ECHOSIGHT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  ECHOSIGHT_COMPLETION_DATASET_TOOL="$<TARGET_FILE:echosight-completion-dataset>"
  ECHOSIGHT_EVAL_COMPLETION_TOOL="$<TARGET_FILE:echosight-eval-completion>"
  ECHOSIGHT_SANITIZER_RUN=$<BOOL:${ECHOSIGHT_SANITIZER_RUN}>)
if(NOT ECHOSIGHT_SANITIZER_RUN)  # tests/CMakeLists.txt: the sanitizers build no tools
  add_dependencies(echosight_completion_tests echosight-completion-dataset echosight-eval-completion)
endif()
echosight_discover_tests(echosight_completion_tests TIMEOUT 600)
