# The core library: physics, analysis, continuum model, job pipeline. No network, no
# database, no global state. Each concern is a folder; sources are picked up by folder.
file(GLOB_RECURSE PILEFLOW_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM PILEFLOW_CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/util/cpu_check.cpp)

# The start-up check of the instruction set (util/cpu_check.h): built for any x86-64, told
# which features the build's -march (PILEFLOW_MARCH, top-level CMakeLists.txt) relies on,
# from the feature macros the compiler defines for it. Its object goes onto the link line
# of every program that links the core, since nothing calls it: it runs as a constructor.
add_library(pileflow_cpu_check OBJECT util/cpu_check.cpp)
target_include_directories(pileflow_cpu_check PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_options(pileflow_cpu_check PRIVATE -march=x86-64 -mtune=generic)
target_compile_definitions(pileflow_cpu_check PRIVATE PILEFLOW_MARCH="${PILEFLOW_MARCH}")
if(PILEFLOW_MARCH)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -march=${PILEFLOW_MARCH} -dM -E -x c++ /dev/null
                  OUTPUT_VARIABLE pileflow_march_macros RESULT_VARIABLE pileflow_march_result)
  if(NOT pileflow_march_result EQUAL 0)
    message(FATAL_ERROR "PILEFLOW_ARCH: the compiler does not take -march=${PILEFLOW_MARCH}")
  endif()
  foreach(feature SSSE3 SSE4_1 SSE4_2 POPCNT AVX AVX2 FMA BMI BMI2 F16C LZCNT MOVBE
                  AVX512F AVX512CD AVX512BW AVX512DQ AVX512VL)
    if(pileflow_march_macros MATCHES "#define __${feature}__ ")
      target_compile_definitions(pileflow_cpu_check PRIVATE PILEFLOW_CPU_NEEDS_${feature})
    endif()
  endforeach()
endif()

# Provenance (core/util/build_info.h): the source revision, compiler and flags in one
# generated source. The revision is read again on every build (util/build_info.cmake), so a
# commit after configuring is what the binaries report; the file, and with it the one
# object, changes only when the revision does.
find_package(Git QUIET)
string(TOUPPER "${CMAKE_BUILD_TYPE}" pileflow_build_type_upper)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${pileflow_build_type_upper}} ${PILEFLOW_MARCH_FLAG}" PILEFLOW_BUILD_FLAGS)
set(pileflow_build_info ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp)
set(pileflow_build_info_command ${CMAKE_COMMAND}
    -DTEMPLATE=${CMAKE_CURRENT_SOURCE_DIR}/util/build_info.cpp.in -DOUTPUT=${pileflow_build_info}
    -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DGIT_EXECUTABLE=${GIT_EXECUTABLE} -DPROJECT_VERSION=${PROJECT_VERSION}
    -DCMAKE_CXX_COMPILER_ID=${CMAKE_CXX_COMPILER_ID} -DCMAKE_CXX_COMPILER_VERSION=${CMAKE_CXX_COMPILER_VERSION}
    -DPILEFLOW_BUILD_FLAGS=${PILEFLOW_BUILD_FLAGS} -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/util/build_info.cmake)
execute_process(COMMAND ${pileflow_build_info_command})  # the file exists from the start
add_custom_target(pileflow_build_info COMMAND ${pileflow_build_info_command} BYPRODUCTS ${pileflow_build_info}
                  COMMENT "Reading the source revision for provenance" VERBATIM)

add_library(pileflow_core STATIC ${PILEFLOW_CORE_SOURCES} ${pileflow_build_info})
# The object list on the link line below is not a build dependency by itself: without
# this, building one program alone (a benchmark, say) in a fresh build folder fails.
add_dependencies(pileflow_core pileflow_build_info pileflow_cpu_check)
target_include_directories(pileflow_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(pileflow_core
  PUBLIC pileflow_proto Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX Threads::Threads
  PRIVATE ZLIB::ZLIB
  INTERFACE $<TARGET_OBJECTS:pileflow_cpu_check>)
