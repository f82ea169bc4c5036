# The inference tests (issue #6): added from the top-level CMakeLists.txt; inference/ sets ECHOSIGHT_TORCH_ON.
# echosight_inference_tests: dataset, FPS, weights, kernel, region segmenter, worker, eval tool;
# echosight_torch_tests (with libtorch): kernel/libtorch parity, training smoke test.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB ECHOSIGHT_INFERENCE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(echosight_inference_tests ${ECHOSIGHT_INFERENCE_TESTS})
target_link_libraries(echosight_inference_tests PRIVATE echosight_core echosight_outputs
                                                        GTest::gtest GTest::gtest_main)
target_compile_definitions(echosight_inference_tests PRIVATE
                           ECHOSIGHT_DATASET_TOOL="$<TARGET_FILE:echosight-seg-dataset>"
                           ECHOSIGHT_EVAL_TOOL="$<TARGET_FILE:echosight-eval-seg>"
                           ECHOSIGHTD_PATH="$<TARGET_FILE:echosightd>"
                           ECHOSIGHT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           ECHOSIGHT_DDS_PROFILE="${ECHOSIGHT_DDS_LOOPBACK_PROFILE}"
                           ECHOSIGHT_SANITIZER_RUN=$<BOOL:${ECHOSIGHT_SANITIZER_RUN}>)
if(NOT ECHOSIGHT_SANITIZER_RUN)
  add_dependencies(echosight_inference_tests echosight-seg-dataset echosight-eval-seg echosightd)
else()  # tests/CMakeLists.txt: the sanitizers build no tools
  add_dependencies(echosight_inference_tests echosightd)
endif()
target_include_directories(echosight_inference_tests PRIVATE ${CMAKE_SOURCE_DIR})
echosight_discover_tests(echosight_inference_tests TIMEOUT 600)
if(ECHOSIGHT_TORCH_ON)
  file(GLOB ECHOSIGHT_TORCH_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/torch/*_test.cpp)
  add_executable(echosight_torch_tests ${ECHOSIGHT_TORCH_TESTS})
  target_link_libraries(echosight_torch_tests PRIVATE echosight_training GTest::gtest
                                                      GTest::gtest_main)
  echosight_discover_tests(echosight_torch_tests TIMEOUT 600)
  # The completion network (issue #7): tests/completion/torch/.
  file(GLOB ECHOSIGHT_COMPLETION_TORCH_TESTS CONFIGURE_DEPENDS
       ${CMAKE_SOURCE_DIR}/tests/completion/torch/*_test.cpp)
  add_executable(echosight_completion_torch_tests ${ECHOSIGHT_COMPLETION_TORCH_TESTS})
  target_link_libraries(echosight_completion_torch_tests PRIVATE echosight_training GTest::gtest
                                                                 GTest::gtest_main)
  echosight_discover_tests(echosight_completion_torch_tests TIMEOUT 600)
endif()
