# PointNet segmentation (issue #6): dataset generator, farthest point sampling, weight files,
# the fixed-size Eigen kernel; with libtorch also the trainer and the kernel/libtorch parity tests.
# Layers (cmake/layers.txt): inference, completion, worker, training; mains in apps/.
echosight_layer_library(inference)
echosight_inline_under_sanitizers(echosight_inference)

add_executable(echosight-seg-dataset apps/seg_dataset_main.cpp)
target_link_libraries(echosight-seg-dataset PRIVATE echosight_inference echosight_cli)
add_executable(echosight-eval-seg apps/eval_seg_main.cpp)
target_link_libraries(echosight-eval-seg PRIVATE echosight_inference echosight_cli)
install(TARGETS echosight-seg-dataset echosight-eval-seg RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Multi-view point cloud completion (issue #7, docs/completion.md): views, training pairs,
# dataset format, metrics and baselines; the libtorch network is in training/ (below).
echosight_layer_library(completion)
echosight_inline_under_sanitizers(echosight_completion)
add_executable(echosight-completion-dataset apps/completion_dataset_main.cpp)
target_link_libraries(echosight-completion-dataset PRIVATE echosight_completion echosight_cli)
add_executable(echosight-eval-completion apps/eval_completion_main.cpp)
target_link_libraries(echosight-eval-completion PRIVATE echosight_completion echosight_cli)
install(TARGETS echosight-completion-dataset echosight-eval-completion
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The budgeted worker (worker/): segmentation, then completion of the object it cut out. The
# daemon runs it when inference.enabled.
echosight_layer_library(worker)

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
  echosight_layer_library(training)
  target_link_libraries(echosight_training PUBLIC ${TORCH_LIBRARIES})
  # Torch's headers warn under -Wextra; they are system headers here.
  target_include_directories(echosight_training SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
  add_executable(echosight-train-seg apps/train_seg_main.cpp)
  target_link_libraries(echosight-train-seg PRIVATE echosight_training echosight_cli)
  install(TARGETS echosight-train-seg RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  add_executable(echosight-train-completion apps/train_completion_main.cpp)
  target_link_libraries(echosight-train-completion PRIVATE echosight_training echosight_cli)
  install(TARGETS echosight-train-completion RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# Tests live under tests/inference (the design card's layout), added from the top level; it
# reads ECHOSIGHT_TORCH_ON.
set(ECHOSIGHT_TORCH_ON ${_es_torch} PARENT_SCOPE)
