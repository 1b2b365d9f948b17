# The core library: physics, analysis, continuum model, job pipeline. No network, no
# database, no global state. Each concern is a folder; sources are picked up by folder.
file(GLOB_RECURSE PILEFLOW_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

# Provenance (core/util/build_info.h): the source revision, compiler and flags in one
# generated source. The revision is read again on every build (util/build_info.cmake), so a
# commit after configuring is what the binaries report; the file, and with it the one
# object, changes only when the revision does.
find_package(Git QUIET)
string(TOUPPER "${CMAKE_BUILD_TYPE}" pileflow_build_type_upper)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${pileflow_build_type_upper}}" PILEFLOW_BUILD_FLAGS)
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
add_dependencies(pileflow_core pileflow_build_info)
target_include_directories(pileflow_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(pileflow_core
  PUBLIC pileflow_proto Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX Threads::Threads
  PRIVATE ZLIB::ZLIB)
