# Fuzz targets: each <name>_fuzz.cpp defines LLVMFuzzerTestOneInput. Every build links each
# with replay_main.cpp into replay_<name>, and ctest (fuzz_replay.<name>) replays the
# committed corpus fuzz/corpus/<name>/. With -DPILEFLOW_FUZZ=ON and clang (scripts/fuzz),
# fuzz_<name> links libFuzzer, with AddressSanitizer and UndefinedBehaviorSanitizer.
set(PILEFLOW_FUZZ_TARGETS checkpoint spec lab_profile scene request)
foreach(name ${PILEFLOW_FUZZ_TARGETS})
  add_executable(replay_${name} ${name}_fuzz.cpp replay_main.cpp)
  target_include_directories(replay_${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(replay_${name} PRIVATE pileflow_server pileflow_core)
  if(BUILD_TESTING)
    add_test(NAME fuzz_replay.${name} COMMAND replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
  if(PILEFLOW_FUZZ)
    add_executable(fuzz_${name} ${name}_fuzz.cpp)
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_SOURCE_DIR})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${name} PRIVATE pileflow_server pileflow_core)
  endif()
endforeach()
add_executable(fuzz_make_seeds make_seeds.cpp)
target_include_directories(fuzz_make_seeds PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(fuzz_make_seeds PRIVATE pileflow_core pileflow_server)
