find_package(GTest REQUIRED)
include(GoogleTest)

# Fast tests: run by `make test`.
add_executable(hexmap_tests
  test_main.cpp
  io_test.cpp
  spatial_test.cpp
  thin_plate_spline_test.cpp
  registration_test.cpp
  mapping_test.cpp
  meshing_test.cpp
  quality_test.cpp
  improvement_test.cpp
  linear_program_test.cpp
  fidelity_test.cpp
  fe_export_test.cpp
  quadratic_test.cpp
  fe_import_test.cpp
  calculix_test.cpp
  frd_test.cpp
  calculix_run_test.cpp
  cli_test.cpp
  templates_test.cpp
  correspondence_test.cpp
  untangle_test.cpp
  workflow_test.cpp
  template_choice_test.cpp
  batch_test.cpp
  shape_model_test.cpp
  connectivity_hash_test.cpp
  npy_test.cpp
  svg_chart_test.cpp
  population_test.cpp
  study_test.cpp
  image_test.cpp
  bone_material_test.cpp
)
target_link_libraries(hexmap_tests PRIVATE hexmap::hexmap hexmap::workflow GTest::gtest
  VTK::IOLegacy VTK::IOXML VTK::FiltersVerdict VTK::CommonDataModel VTK::IOImage VTK::FiltersCore nlohmann_json::nlohmann_json)
target_compile_definitions(hexmap_tests PRIVATE
  HEXMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HEXMAP_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  HEXMAP_CLI="$<TARGET_FILE:hexmap_cli>")
hexmap_set_warnings(hexmap_tests)
add_dependencies(hexmap_tests hexmap_cli)
gtest_discover_tests(hexmap_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-*Slow*")

# Slow real-data tests (label `slow`): run by `make test-slow` and in CI.
gtest_discover_tests(hexmap_tests TEST_PREFIX "slow." TEST_FILTER "*Slow*"
  DISCOVERY_TIMEOUT 60 PROPERTIES LABELS slow)

# The Snakemake workflow on two quick subjects against `hexmap batch` (byte-identical meshes);
# skipped, saying so, when snakemake is not installed.
add_test(NAME slow.snakemake_workflow
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/snakemake_test.py --hexmap $<TARGET_FILE:hexmap_cli>
          --work ${CMAKE_CURRENT_BINARY_DIR}/snakemake_test --cohort quick)
set_tests_properties(slow.snakemake_workflow PROPERTIES LABELS slow SKIP_RETURN_CODE 77 TIMEOUT 1200)

# The install rule puts the tool at PREFIX/bin/hexmap, and it runs from there.
add_test(NAME install_puts_the_tool_in_bin
  COMMAND sh -c "rm -rf '${CMAKE_CURRENT_BINARY_DIR}/install_test' && \
${CMAKE_COMMAND} --install '${PROJECT_BINARY_DIR}' --prefix '${CMAKE_CURRENT_BINARY_DIR}/install_test' > /dev/null && \
'${CMAKE_CURRENT_BINARY_DIR}/install_test/bin/hexmap' --version")
