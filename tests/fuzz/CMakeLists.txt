# libFuzzer target for the SCIP 2.0 decoder (clang only). Not part of `all`: run_fuzz.sh builds it
# in its own clang build directory with -fsanitize=fuzzer,address,undefined and runs it.
add_executable(fuzz_scip_decoder EXCLUDE_FROM_ALL
  fuzz_scip_decoder.cpp
  ${PROJECT_SOURCE_DIR}/drivers/hokuyo/scip_codec.cpp
  ${PROJECT_SOURCE_DIR}/drivers/hokuyo/scip_decoder.cpp)
target_include_directories(fuzz_scip_decoder PRIVATE
  ${PROJECT_SOURCE_DIR}/drivers ${PROJECT_SOURCE_DIR}/hal/include)
target_link_libraries(fuzz_scip_decoder PRIVATE forklift_options)
target_compile_options(fuzz_scip_decoder PRIVATE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_link_options(fuzz_scip_decoder PRIVATE -fsanitize=fuzzer,address,undefined)
