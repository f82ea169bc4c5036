# Fuzz targets (docs/reliability.md): one per reader of outside input, each a
# LLVMFuzzerTestOneInput in <name>_fuzz.cpp. In an ordinary build (plain, ASan) they make one
# regression program (corpus_driver.cpp) that ctest runs over each target's seed corpus,
# corpus/<name>/ (tests/fuzz/make_corpus wrote them), and over the real files of the repository
# and ../shared/data where there are some (Fuzz.<name>Corpus). With ECHOSIGHT_FUZZ=ON (clang,
# scripts/fuzz) each is a libFuzzer binary instead, and every library is built with coverage.
set(ECHOSIGHT_FUZZ_TARGETS stl obj ply mha config_toml weights seg_dataset completion_dataset
    poses_csv frames_csv candump plus_xml rtde headset_dds mcap)
set(_es_extra_mha "")
foreach(_f NwirePhantomFreehand.igs.mha UltrasonixCurvilinearScanConvertedData.igs.mha)
  if(EXISTS ${ECHOSIGHT_DATA_DIR}/plus/${_f})
    list(APPEND _es_extra_mha ${ECHOSIGHT_DATA_DIR}/plus/${_f})
  endif()
endforeach()
set(_es_extra_plus_xml "")
if(EXISTS ${ECHOSIGHT_DATA_DIR}/plus)
  file(GLOB _es_extra_plus_xml ${ECHOSIGHT_DATA_DIR}/plus/*.xml)
endif()
file(GLOB _es_extra_config_toml ${CMAKE_SOURCE_DIR}/systemd/*.toml
     ${CMAKE_SOURCE_DIR}/systemd/examples/*.toml ${CMAKE_SOURCE_DIR}/pipeline/eval/scenes/*.toml)
file(GLOB _es_extra_weights ${CMAKE_SOURCE_DIR}/inference/weights/*.esw)

add_custom_target(echosight_fuzz_all)
if(ECHOSIGHT_FUZZ)
  foreach(_t IN LISTS ECHOSIGHT_FUZZ_TARGETS)
    set(_exe echosight_fuzz_${_t})
    add_executable(${_exe} ${_t}_fuzz.cpp)
    target_link_options(${_exe} PRIVATE -fsanitize=fuzzer)
    target_include_directories(${_exe} PRIVATE ${CMAKE_SOURCE_DIR})
    target_link_libraries(${_exe} PRIVATE echosight_core echosight_inference echosight_completion
                                          echosight_headset)
    target_compile_definitions(${_exe} PRIVATE
                               ECHOSIGHT_DDS_PROFILE="${ECHOSIGHT_DDS_LOOPBACK_PROFILE}")
    add_dependencies(echosight_fuzz_all ${_exe})
  endforeach()
  return()
endif()

# One regression program for every target (one link instead of twelve): each target's
# LLVMFuzzerTestOneInput is renamed echosight_fuzz_<target>, and corpus_driver.cpp picks one
# by its first argument.
set(_es_fuzz_sources "")
set(_es_fuzz_table "")
foreach(_t IN LISTS ECHOSIGHT_FUZZ_TARGETS)
  set(_src ${CMAKE_CURRENT_SOURCE_DIR}/${_t}_fuzz.cpp)
  list(APPEND _es_fuzz_sources ${_src})
  set_source_files_properties(${_src} PROPERTIES COMPILE_DEFINITIONS
                              LLVMFuzzerTestOneInput=echosight_fuzz_${_t})
  string(APPEND _es_fuzz_table "ECHOSIGHT_FUZZ_TARGET(${_t})\n")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/fuzz_targets.inc "${_es_fuzz_table}")
add_executable(echosight_fuzz_regress corpus_driver.cpp ${_es_fuzz_sources})
# The targets are compiled one by one: each renames the entry point with a macro.
set_target_properties(echosight_fuzz_regress PROPERTIES UNITY_BUILD OFF)
target_include_directories(echosight_fuzz_regress PRIVATE ${CMAKE_SOURCE_DIR}
                           ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(echosight_fuzz_regress PRIVATE echosight_core echosight_inference
                                                     echosight_completion echosight_headset)
target_compile_definitions(echosight_fuzz_regress PRIVATE
                           ECHOSIGHT_DDS_PROFILE="${ECHOSIGHT_DDS_LOOPBACK_PROFILE}")
add_dependencies(echosight_fuzz_all echosight_fuzz_regress)
foreach(_t IN LISTS ECHOSIGHT_FUZZ_TARGETS)
  add_test(NAME Fuzz.${_t}Corpus COMMAND echosight_fuzz_regress ${_t}
                                         ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${_t} ${_es_extra_${_t}})
endforeach()
