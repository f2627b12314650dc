# libFuzzer harnesses (clang only; tools/fuzz configures and runs them). The whole build is
# compiled with -fsanitize=fuzzer-no-link,address,undefined when FACESCULPT_FUZZ is on, so the
# library code the harnesses reach is instrumented and checked.
foreach(harness fuzz_model fuzz_obj fuzz_target fuzz_script)
  add_executable(${harness} ${harness}.cc)
  target_link_libraries(${harness} PRIVATE facesculpt_core)
  target_link_options(${harness} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
# The model fuzzer's seed: the smallest model the loader accepts.
add_executable(make_model_seed make_model_seed.cc)
target_link_libraries(make_model_seed PRIVATE facesculpt_core)
