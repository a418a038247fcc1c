# A benchmark: one program printing its figures, reading data from the project and ../shared.
function(hexmap_add_bench name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE hexmap::hexmap)
  target_compile_definitions(${name} PRIVATE
    HEXMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    HEXMAP_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  hexmap_set_warnings(${name})
endfunction()

# Timings of map and of the whole chain.
hexmap_add_bench(hexmap_bench bench_main.cpp)
# How consistently the registration carries template points onto shape-model instances whose
# correspondence is known.
hexmap_add_bench(hexmap_bench_correspondence bench_correspondence.cpp)
