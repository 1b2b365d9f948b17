#pragma once
// The libFuzzer entry point that every target in fuzz/ defines. Each target also links with
// replay_main.cpp, which runs it over a corpus folder (the ctest fuzz_replay.*).
#include <cstddef>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
