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
  fe_import_test.cpp
  calculix_test.cpp
  cli_test.cpp
  templates_test.cpp
  correspondence_test.cpp
  untangle_test.cpp
  shape_model_test.cpp
  connectivity_hash_test.cpp
  npy_test.cpp
  svg_chart_test.cpp
  population_test.cpp
)
target_link_libraries(hexmap_tests PRIVATE hexmap::hexmap GTest::gtest
  VTK::IOLegacy VTK::IOXML VTK::FiltersVerdict VTK::CommonDataModel VTK::IOImage nlohmann_json::nlohmann_json)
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
