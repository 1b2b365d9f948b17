# The core library: physics, analysis, continuum model, job pipeline. No network, no
# database, no global state. Each concern is a folder; sources are picked up by folder.
file(GLOB_RECURSE PILEFLOW_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(pileflow_core STATIC ${PILEFLOW_CORE_SOURCES})
target_include_directories(pileflow_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(pileflow_core
  PUBLIC pileflow_proto Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX Threads::Threads
  PRIVATE ZLIB::ZLIB)
