add_library(pileflow_proto STATIC pileflow.proto)
protobuf_generate(TARGET pileflow_proto LANGUAGE cpp)
target_include_directories(pileflow_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(pileflow_proto PUBLIC protobuf::libprotobuf)
# Generated code is not ours to lint.
target_compile_options(pileflow_proto PRIVATE -w)
