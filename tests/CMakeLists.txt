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
  fe_export_test.cpp
  calculix_test.cpp
)
target_link_libraries(hexmap_tests PRIVATE hexmap::hexmap GTest::gtest
  VTK::IOLegacy VTK::IOXML VTK::FiltersVerdict VTK::CommonDataModel)
target_compile_definitions(hexmap_tests PRIVATE
  HEXMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HEXMAP_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
hexmap_set_warnings(hexmap_tests)
gtest_discover_tests(hexmap_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-*Slow*")

# Slow real-data tests (label `slow`): run by `make test-slow` and in CI.
gtest_discover_tests(hexmap_tests TEST_PREFIX "slow." TEST_FILTER "*Slow*"
  DISCOVERY_TIMEOUT 60 PROPERTIES LABELS slow)
