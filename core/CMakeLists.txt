# The core library: physics, analysis, continuum model, job pipeline. No network, no
# database, no global state. Each concern is a folder; sources are picked up by folder.
file(GLOB_RECURSE PILEFLOW_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

# Provenance (core/util/build_info.h): the source revision, compiler and flags, recorded at
# configure time into one generated source, so that a new revision recompiles only that file.
find_package(Git QUIET)
set(PILEFLOW_REVISION "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --abbrev=12
                  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE pileflow_git_revision
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE pileflow_git_result)
  if(pileflow_git_result EQUAL 0 AND pileflow_git_revision)
    set(PILEFLOW_REVISION "${pileflow_git_revision}")
  endif()
endif()
string(TOUPPER "${CMAKE_BUILD_TYPE}" pileflow_build_type_upper)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${pileflow_build_type_upper}}" PILEFLOW_BUILD_FLAGS)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/util/build_info.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp @ONLY)

add_library(pileflow_core STATIC ${PILEFLOW_CORE_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp)
target_include_directories(pileflow_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(pileflow_core
  PUBLIC pileflow_proto Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX Threads::Threads
  PRIVATE ZLIB::ZLIB)
