find_package(GTest REQUIRED)
include(GoogleTest)
link_libraries(facesculpt_source_paths)  # every test finds the checkout's assets and data

# Geometry, file formats and the CG: no data, no GPU.
add_executable(unit_tests
  obj_io_test.cc
  target_io_test.cc
  mesh_test.cc
  bvh_test.cc
  pcg_test.cc
  closed_skin_test.cc
  atomic_output_test.cc
  deformation_transfer_test.cc
  anatomy_sites_test.cc
  fold_relaxation_test.cc
  mesh_folds_test.cc
  patch_layout_test.cc
)
target_link_libraries(unit_tests PRIVATE facesculpt_core GTest::gtest_main)
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60)

# The solver backend choice shared by the CLI and the studio (no device needed).
add_executable(solver_backend_tests solver_backend_test.cc)
target_link_libraries(solver_backend_tests PRIVATE facesculpt_ui_common GTest::gtest_main)
gtest_discover_tests(solver_backend_tests DISCOVERY_TIMEOUT 60)

# The stand-in corpus, built in memory from ../shared/data (or $FACESCULPT_DATA).
# One ctest entry for the whole binary: its suites build their corpus once (SetUpTestSuite,
# ~25 s), where a process per test built it again for each of them.
add_executable(corpus_tests corpus_test.cc subject_draw_test.cc)
target_link_libraries(corpus_tests PRIVATE facesculpt_core GTest::gtest_main)
add_test(NAME corpus_suites COMMAND corpus_tests)
set_tests_properties(corpus_suites PROPERTIES TIMEOUT 900)

# The command-line program, as a user runs it: outputs, determinism, errors.
add_executable(cli_tests cli_test.cc)
target_link_libraries(cli_tests PRIVATE facesculpt_core facesculpt_features GTest::gtest_main)
target_compile_definitions(cli_tests PRIVATE FACESCULPT_BINARY="$<TARGET_FILE:facesculpt>"
  TEST_MODEL="${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm")
add_dependencies(cli_tests facesculpt)
gtest_discover_tests(cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)

# The model: built from a small stand-in corpus that ctest makes once (fixture).
set(TEST_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/test-corpus)
add_test(NAME make_test_corpus
  COMMAND facesculpt corpus --subjects 24 --seed 3 --quiet --force --out ${TEST_CORPUS})
set_tests_properties(make_test_corpus PROPERTIES FIXTURES_SETUP test_corpus TIMEOUT 600)
add_executable(model_tests model_test.cc subdivision_test.cc solver_test.cc alm_assembly_test.cc bone_fit_test.cc editor_test.cc
  expression_test.cc edit_sequences_test.cc
  sculpt_cli_test.cc character_test.cc)
target_link_libraries(model_tests PRIVATE facesculpt_core facesculpt_features GTest::gtest_main)
if(FACESCULPT_HAVE_CERES)  # the agreement tests with Ceres are compiled in only then
  target_link_libraries(model_tests PRIVATE facesculpt_ceres)
endif()
target_compile_definitions(model_tests PRIVATE TEST_CORPUS_DIR="${TEST_CORPUS}" TEST_CORPUS_SEED=3
  FACESCULPT_BINARY="$<TARGET_FILE:facesculpt>")
add_dependencies(model_tests facesculpt)
gtest_discover_tests(model_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_corpus TIMEOUT 600)

# The Vulkan backend on lavapipe, validation layers on (tools/test pins the lavapipe driver).
if(FACESCULPT_HAVE_VULKAN)
add_executable(vulkan_tests vulkan_solver_test.cc device_layout_test.cc)
target_link_libraries(vulkan_tests PRIVATE facesculpt_vulkan facesculpt_core GTest::gtest_main)
target_compile_definitions(vulkan_tests PRIVATE TEST_CORPUS_DIR="${TEST_CORPUS}")
gtest_discover_tests(vulkan_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_corpus TIMEOUT 900)
endif()

# The Vulkan backend calls no global Vulkan function: all go through its contexts' own tables
# (docs/design.md#vulkan-dispatch), so its only loader symbol is vkGetInstanceProcAddr.
if(FACESCULPT_HAVE_VULKAN)
  add_test(NAME vulkan_calls_through_its_tables
    COMMAND sh -c "nm -u \"$1\" | grep -E ' vk[A-Z]' | grep -v ' vkGetInstanceProcAddr$' && exit 1 || exit 0" sh
            $<TARGET_FILE:facesculpt_vulkan>)
endif()

# A model of the fixture corpus, for the embedding example, the installed package and the studio.
add_test(NAME make_test_model
  COMMAND facesculpt build --corpus ${TEST_CORPUS} --patches 60 --quiet --force --out ${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm)
set_tests_properties(make_test_model PROPERTIES FIXTURES_REQUIRED test_corpus FIXTURES_SETUP test_model TIMEOUT 600)
# The embedding example on a device it creates itself.
if(FACESCULPT_HAVE_VULKAN)
  add_test(NAME embed_vulkan COMMAND embed_vulkan ${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm)
  set_tests_properties(embed_vulkan PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)
endif()

# The installed package, as a game engine's build would use it: install into a scratch prefix,
# configure and build tests/consumer against it (which also compiles every installed header on
# its own), run it on the test model. EXPECT_VULKAN: whether the package must have Vulkan.
add_test(NAME installed_package_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}/tests/consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer -DMODEL=${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm
          -DEXPECT_VULKAN=${FACESCULPT_HAVE_VULKAN}
          -P ${CMAKE_SOURCE_DIR}/tests/consumer/run.cmake)
set_tests_properties(installed_package_consumer PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)
# A host in C over the installed libfacesculpt.so (its C ABI only): on the cpu, and on a Vulkan
# device of its own when the library has the Vulkan backend (docs/embedding.md#c).
add_test(NAME c_abi_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}/tests/c_consumer
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/c_consumer -DMODEL=${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm
          -DEXPECT_VULKAN=${FACESCULPT_C_VULKAN} -DSCRATCH=ON
          -P ${CMAKE_SOURCE_DIR}/tests/consumer/run.cmake)
set_tests_properties(c_abi_consumer PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)
# The C ABI on a host's device through the host's own proc-addr, which loses the device on
# request (tests/vulkan_interposer.h); the host's device comes from the static library.
if(FACESCULPT_C_VULKAN)
  add_executable(c_abi_device_tests c_abi_device_test.cc)
  target_link_libraries(c_abi_device_tests PRIVATE facesculpt_c facesculpt_vulkan facesculpt_core GTest::gtest_main)
  target_compile_definitions(c_abi_device_tests PRIVATE TEST_MODEL="${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm")
  gtest_discover_tests(c_abi_device_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)
endif()

# The studio without a display: frames, screenshots, picking (validation layer on).
if(FACESCULPT_HAVE_STUDIO)
add_executable(studio_tests studio_test.cc)
target_link_libraries(studio_tests PRIVATE facesculpt_core GTest::gtest_main)
target_compile_definitions(studio_tests PRIVATE FACESCULPT_STUDIO_BINARY="$<TARGET_FILE:facesculpt-studio>"
  FACESCULPT_BINARY="$<TARGET_FILE:facesculpt>"
  TEST_MODEL="${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm")
add_dependencies(studio_tests facesculpt-studio facesculpt)
gtest_discover_tests(studio_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)
# The studio's input controllers driven by synthetic events, on the CPU solver: no window, no GPU.
add_executable(studio_controller_tests studio_controller_test.cc)
target_link_libraries(studio_controller_tests PRIVATE facesculpt_studio_ui facesculpt_core GTest::gtest_main)
target_compile_definitions(studio_controller_tests PRIVATE TEST_MODEL="${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm")
gtest_discover_tests(studio_controller_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)
endif()

# The Python module under pytest (tests/python, docs/python.md): the model's shapes, ops as
# dicts, errors, undo, both backends and the validation hooks against NumPy, on the test model.
if(FACESCULPT_HAVE_PYTHON)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, pytest" RESULT_VARIABLE FACESCULPT_PYTEST_MISSING
    OUTPUT_QUIET ERROR_QUIET)
  if(FACESCULPT_PYTEST_MISSING)
    message(STATUS "facesculpt: the Python module's tests are not registered because ${Python3_EXECUTABLE} has no numpy or pytest (install python3-numpy python3-pytest)")
  else()
    add_test(NAME python_module
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -rs -p no:cacheprovider ${CMAKE_SOURCE_DIR}/tests/python)
    set_tests_properties(python_module PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 900
      ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:facesculpt_python>;PYTHONDONTWRITEBYTECODE=1;FACESCULPT_TEST_MODEL=${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm")
  endif()
endif()

# The random-edit soak (docs/reliability.md#random-edit-soak): seeded op sequences through the
# editor on the CPU solver and, with Vulkan, a few on the Vulkan backend; a short run here, the
# long one by FACESCULPT_SOAK_SEQUENCES.
add_executable(soak_tests soak_test.cc)
target_link_libraries(soak_tests PRIVATE facesculpt_core facesculpt_features facesculpt_ui_common GTest::gtest_main)
if(FACESCULPT_HAVE_VULKAN)
  target_link_libraries(soak_tests PRIVATE facesculpt_vulkan)
endif()
target_compile_definitions(soak_tests PRIVATE TEST_MODEL="${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm")
gtest_discover_tests(soak_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)

# Saves that survive a kill (docs/reliability.md#saves-that-survive-a-kill): writers of
# sessions, models and GLBs SIGKILLed at random points, on the test model.
add_executable(kill_tests atomic_kill_test.cc)
target_link_libraries(kill_tests PRIVATE facesculpt_core GTest::gtest_main)
target_compile_definitions(kill_tests PRIVATE TEST_MODEL="${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm")
gtest_discover_tests(kill_tests DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 600)

# The exported character in Blender's and Godot 3's own glTF importers, headless
# (tools/import-check; `ctest -L import_check`): fails without blender or godot3, which
# tools/test installs (tools/setup does not: 188 MB of packages, 700 MB installed). Outputs
# (blender.json, godot.json, render.png, timings.json, logs) kept in import-check/.
add_executable(import_check_tests import_check_test.cc)
target_link_libraries(import_check_tests PRIVATE GTest::gtest_main)
target_compile_definitions(import_check_tests PRIVATE FACESCULPT_BINARY="$<TARGET_FILE:facesculpt>"
  TEST_MODEL="${CMAKE_CURRENT_BINARY_DIR}/test-model.fsm" IMPORT_CHECK_OUT="${CMAKE_CURRENT_BINARY_DIR}/import-check")
add_dependencies(import_check_tests facesculpt)
add_test(NAME import_check COMMAND import_check_tests)
set_tests_properties(import_check PROPERTIES FIXTURES_REQUIRED test_model TIMEOUT 1200 LABELS import_check)
