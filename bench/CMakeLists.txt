add_executable(hexmap_bench
  bench_main.cpp)
target_link_libraries(hexmap_bench PRIVATE hexmap::hexmap)
target_compile_definitions(hexmap_bench PRIVATE
  HEXMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HEXMAP_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
hexmap_set_warnings(hexmap_bench)

add_executable(hexmap_bench_correspondence
  bench_correspondence.cpp)
target_link_libraries(hexmap_bench_correspondence PRIVATE hexmap::hexmap)
target_compile_definitions(hexmap_bench_correspondence PRIVATE
  HEXMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HEXMAP_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
hexmap_set_warnings(hexmap_bench_correspondence)
