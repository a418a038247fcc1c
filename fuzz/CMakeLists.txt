# libFuzzer targets for the file readers (clang only):
#   CXX=clang++ cmake -S . -B build-fuzz -DHEXMAP_BUILD_FUZZ=ON -DHEXMAP_BUILD_TESTS=OFF -DHEXMAP_BUILD_BENCH=OFF
# The readers are compiled again into a private library so that the fuzzer and sanitizer
# flags apply to the code under test without touching the hexmap target.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "HEXMAP_BUILD_FUZZ needs clang (configure with CXX=clang++)")
endif()

set(HEXMAP_FUZZ_COMPILE_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined -g)

add_library(hexmap_io_fuzz STATIC
  ${PROJECT_SOURCE_DIR}/src/hexmap/core/surface.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/atomic_file.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/io.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/stl.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/obj.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/ply.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/vtk_legacy.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/vtk_xml.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/vtk_messages.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/fe_import.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/read_abaqus.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/read_febio.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/read_gmsh.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/read_frd.cpp
  ${PROJECT_SOURCE_DIR}/src/hexmap/io/read_ccx_dat.cpp)
target_compile_features(hexmap_io_fuzz PUBLIC cxx_std_20)
target_include_directories(hexmap_io_fuzz PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(hexmap_io_fuzz PUBLIC Eigen3::Eigen
  PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::IOXML VTK::IOLegacy)
target_compile_options(hexmap_io_fuzz PRIVATE ${HEXMAP_FUZZ_COMPILE_FLAGS})
hexmap_set_warnings(hexmap_io_fuzz)

foreach(fuzzer fuzz_surface fuzz_hex_grid fuzz_fe_mesh fuzz_frd)
  add_executable(${fuzzer} ${fuzzer}.cpp)
  target_link_libraries(${fuzzer} PRIVATE hexmap_io_fuzz)
  target_compile_options(${fuzzer} PRIVATE ${HEXMAP_FUZZ_COMPILE_FLAGS})
  target_link_options(${fuzzer} PRIVATE -fsanitize=fuzzer,address,undefined)
  hexmap_set_warnings(${fuzzer})
endforeach()
