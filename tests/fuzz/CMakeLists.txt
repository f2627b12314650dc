# libFuzzer harnesses (clang only; tools/fuzz configures and runs them). The whole build is
# compiled with -fsanitize=fuzzer-no-link,address,undefined when FACESCULPT_FUZZ is on, so the
# library code the harnesses reach is instrumented and checked.
foreach(harness fuzz_model fuzz_obj fuzz_target fuzz_script fuzz_character)
  add_executable(${harness} ${harness}.cc)
  target_link_libraries(${harness} PRIVATE facesculpt_core)
  target_link_options(${harness} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
# Seeds: the smallest model the loader accepts; a small GLB with a character code.
foreach(seed make_model_seed make_character_seed)
  add_executable(${seed} ${seed}.cc)
  target_link_libraries(${seed} PRIVATE facesculpt_core)
endforeach()
