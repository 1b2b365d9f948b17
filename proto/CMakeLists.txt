add_library(pileflow_proto STATIC pileflow.proto)
protobuf_generate(TARGET pileflow_proto LANGUAGE cpp)
target_include_directories(pileflow_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(pileflow_proto PUBLIC protobuf::libprotobuf)
# Generated code is not ours to lint.
target_compile_options(pileflow_proto PRIVATE -w)

# What pileflowd and the pileflow client both speak, beyond the messages: the protocol's
# constants (protocol.h) and the CURVE key and users files (keys.h). Both sides link it;
# the client links nothing of the server.
add_library(pileflow_protocol STATIC keys.cpp)
target_include_directories(pileflow_protocol PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(pileflow_protocol PUBLIC pileflow_core cppzmq)
