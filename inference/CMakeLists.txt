# PointNet segmentation (issue #6): dataset generator, farthest point sampling, weight files,
# the fixed-size Eigen kernel; with libtorch also the trainer and the kernel/libtorch parity tests.
file(GLOB ECHOSIGHT_INFERENCE_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/dataset/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/kernel/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp)
list(FILTER ECHOSIGHT_INFERENCE_SOURCES EXCLUDE REGEX ".*_main\\.cpp$")
add_library(echosight_inference STATIC ${ECHOSIGHT_INFERENCE_SOURCES})
target_include_directories(echosight_inference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(echosight_inference PUBLIC echosight_core)

add_executable(echosight-seg-dataset dataset/seg_dataset_main.cpp)
target_link_libraries(echosight-seg-dataset PRIVATE echosight_inference CLI11::CLI11)
add_executable(echosight-eval-seg eval/eval_seg_main.cpp)
target_link_libraries(echosight-eval-seg PRIVATE echosight_inference CLI11::CLI11)
install(TARGETS echosight-seg-dataset echosight-eval-seg RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Multi-view point cloud completion (issue #7, docs/completion.md): views, training pairs,
# dataset format, metrics and baselines; the libtorch network is in training/ (below).
file(GLOB ECHOSIGHT_COMPLETION_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/completion/*.cpp)
list(FILTER ECHOSIGHT_COMPLETION_SOURCES EXCLUDE REGEX ".*_main\\.cpp$")
add_library(echosight_completion STATIC ${ECHOSIGHT_COMPLETION_SOURCES})
target_link_libraries(echosight_completion PUBLIC echosight_inference)
add_executable(echosight-completion-dataset completion/completion_dataset_main.cpp)
target_link_libraries(echosight-completion-dataset PRIVATE echosight_completion CLI11::CLI11)
add_executable(echosight-eval-completion completion/eval_completion_main.cpp)
target_link_libraries(echosight-eval-completion PRIVATE echosight_completion CLI11::CLI11)
install(TARGETS echosight-completion-dataset echosight-eval-completion
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The budgeted worker (worker/): segmentation, then completion of the object it cut out. The
# daemon runs it when inference.enabled.
file(GLOB ECHOSIGHT_WORKER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/worker/*.cpp)
add_library(echosight_worker STATIC ${ECHOSIGHT_WORKER_SOURCES})
target_link_libraries(echosight_worker PUBLIC echosight_inference echosight_completion)
target_link_libraries(echosightd PRIVATE echosight_worker)

# libtorch (Debian libtorch-dev) builds the trainer and the parity tests. AUTO: when found.
set(ECHOSIGHT_TORCH AUTO CACHE STRING "Build the libtorch trainer and parity tests: AUTO, ON, OFF")
set_property(CACHE ECHOSIGHT_TORCH PROPERTY STRINGS AUTO ON OFF)
set(_es_torch OFF)
if(NOT ECHOSIGHT_TORCH STREQUAL "OFF")
  if(ECHOSIGHT_TORCH STREQUAL "ON")
    find_package(Torch REQUIRED)
  else()
    find_package(Torch QUIET)
  endif()
  if(Torch_FOUND OR TORCH_FOUND)
    set(_es_torch ON)
  else()
    message(STATUS "inference: libtorch not found: trainer and parity tests not built")
  endif()
endif()

if(_es_torch)
  message(STATUS "inference: libtorch found: trainer and parity tests on")
  # Torch's imported targets are visible to bench/ (echosight_bench_seg) too.
  get_property(_es_torch_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_t IN LISTS _es_torch_targets)
    set_property(TARGET ${_t} PROPERTY IMPORTED_GLOBAL TRUE)
  endforeach()
  file(GLOB ECHOSIGHT_TRAINING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/training/*.cpp)
  list(FILTER ECHOSIGHT_TRAINING_SOURCES EXCLUDE REGEX ".*_main\\.cpp$")
  add_library(echosight_training STATIC ${ECHOSIGHT_TRAINING_SOURCES})
  target_link_libraries(echosight_training PUBLIC echosight_inference echosight_completion
                                                  ${TORCH_LIBRARIES})
  # Torch's headers warn under -Wextra; they are system headers here.
  target_include_directories(echosight_training SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
  add_executable(echosight-train-seg training/train_seg_main.cpp)
  target_link_libraries(echosight-train-seg PRIVATE echosight_training CLI11::CLI11)
  install(TARGETS echosight-train-seg RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  add_executable(echosight-train-completion training/train_completion_main.cpp)
  target_link_libraries(echosight-train-completion PRIVATE echosight_training CLI11::CLI11)
  install(TARGETS echosight-train-completion RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# Tests live under tests/inference (the design card's layout); _es_torch is inherited.
if(ECHOSIGHT_BUILD_TESTS)
  add_subdirectory(${CMAKE_SOURCE_DIR}/tests/inference ${CMAKE_BINARY_DIR}/tests/inference)
endif()
