find_package(GTest REQUIRED)
include(GoogleTest)

# Geometry and file formats: no data, no GPU.
add_executable(unit_tests
  obj_io_test.cc
  target_io_test.cc
  mesh_test.cc
  bvh_test.cc
  closed_skin_test.cc
  atomic_output_test.cc
)
target_link_libraries(unit_tests PRIVATE facesculpt_core GTest::gtest_main)
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60)

# The stand-in corpus, built in memory from ../shared/data (or $FACESCULPT_DATA).
add_executable(corpus_tests corpus_test.cc subject_draw_test.cc)
target_link_libraries(corpus_tests PRIVATE facesculpt_core GTest::gtest_main)
gtest_discover_tests(corpus_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The command-line program, as a user runs it: outputs, determinism, errors.
add_executable(cli_tests cli_test.cc)
target_link_libraries(cli_tests PRIVATE facesculpt_core GTest::gtest_main)
target_compile_definitions(cli_tests PRIVATE FACESCULPT_BINARY="$<TARGET_FILE:facesculpt>")
add_dependencies(cli_tests facesculpt)
gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
