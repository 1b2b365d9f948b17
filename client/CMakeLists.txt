file(GLOB PILEFLOW_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(pileflow ${PILEFLOW_CLIENT_SOURCES})
target_include_directories(pileflow PRIVATE ${CMAKE_SOURCE_DIR})
# The client speaks the protocol and runs the core; it links nothing of the server.
target_link_libraries(pileflow PRIVATE pileflow_protocol pileflow_core CLI11::CLI11 cppzmq)
