cmake_minimum_required(VERSION 3.22)
project(hexmap VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "All-hexahedral bone meshes by registered building blocks")

option(HEXMAP_WERROR "Treat compiler warnings as errors" OFF)
option(HEXMAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HEXMAP_BUILD_TESTS "Build the tests" ON)
option(HEXMAP_BUILD_BENCH "Build the benchmarks" ON)
option(HEXMAP_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
# (C is enabled because Debian's VTK looks up MPI's C interface for some rendering modules.)
find_package(VTK 9 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel IOXML IOLegacy
  RenderingCore RenderingOpenGL2 RenderingAnnotation RenderingFreeType
  InteractionStyle IOImage FiltersGeometry FiltersCore FiltersSources FiltersVerdict)

include(cmake/HexmapWarnings.cmake)

# ---------------------------------------------------------------- library
add_library(hexmap
  # core
  src/hexmap/core/surface.cpp
  # io: one format per file
  src/hexmap/io/atomic_file.cpp
  src/hexmap/io/io.cpp
  src/hexmap/io/stl.cpp
  src/hexmap/io/obj.cpp
  src/hexmap/io/ply.cpp
  src/hexmap/io/vtk_legacy.cpp
  src/hexmap/io/vtk_xml.cpp
  src/hexmap/io/vtk_messages.cpp
  src/hexmap/io/fe_export.cpp
  src/hexmap/io/abaqus.cpp
  src/hexmap/io/febio.cpp
  src/hexmap/io/gmsh.cpp
  src/hexmap/io/mesh_io.cpp
  src/hexmap/io/fe_import.cpp
  src/hexmap/io/read_abaqus.cpp
  src/hexmap/io/read_febio.cpp
  src/hexmap/io/read_gmsh.cpp
  src/hexmap/io/read_frd.cpp
  src/hexmap/io/read_ccx_dat.cpp
  src/hexmap/io/npy.cpp
  src/hexmap/io/image.cpp
  # algorithms: one per file, a folder per stage of the pipeline
  src/hexmap/algorithms/spatial.cpp
  src/hexmap/algorithms/registration/registration.cpp
  src/hexmap/algorithms/registration/surface_registration.cpp
  src/hexmap/algorithms/registration/mirror.cpp
  src/hexmap/algorithms/morph/morph.cpp
  src/hexmap/algorithms/morph/enclose.cpp
  src/hexmap/algorithms/morph/displacement.cpp
  src/hexmap/algorithms/morph/thin_plate_spline.cpp
  src/hexmap/algorithms/morph/harmonic.cpp
  src/hexmap/algorithms/morph/mapping.cpp
  src/hexmap/algorithms/meshing/block_topology.cpp
  src/hexmap/algorithms/meshing/seeding.cpp
  src/hexmap/algorithms/meshing/meshing.cpp
  src/hexmap/algorithms/meshing/carried_mesh.cpp
  src/hexmap/algorithms/meshing/quadratic.cpp
  src/hexmap/algorithms/improvement/linear_program.cpp
  src/hexmap/algorithms/improvement/hex_optimization.cpp
  src/hexmap/algorithms/improvement/untangle.cpp
  src/hexmap/algorithms/improvement/improvement.cpp
  src/hexmap/algorithms/templates/block_templates.cpp
  src/hexmap/algorithms/templates/voxel_blocks.cpp
  src/hexmap/algorithms/quality/quality.cpp
  src/hexmap/algorithms/quality/fidelity.cpp
  src/hexmap/algorithms/quality/correspondence.cpp
  src/hexmap/algorithms/quality/surface_check.cpp
  src/hexmap/algorithms/quality/connectivity_hash.cpp
  src/hexmap/algorithms/population/shape_model.cpp
  src/hexmap/algorithms/study/regions.cpp
  src/hexmap/algorithms/study/frame.cpp
  src/hexmap/algorithms/material/bone_material.cpp
  src/hexmap/algorithms/pipeline.cpp
  # render: text charts (SVG) need no rendering library; the VTK pictures are hexmap_render's
  src/hexmap/render/svg_chart.cpp
)
add_library(hexmap::hexmap ALIAS hexmap)
target_compile_features(hexmap PUBLIC cxx_std_20)
target_include_directories(hexmap PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_link_libraries(hexmap
  PUBLIC Eigen3::Eigen
  PRIVATE nanoflann::nanoflann TBB::tbb
          VTK::CommonCore VTK::CommonDataModel VTK::IOXML VTK::IOLegacy VTK::IOImage)
hexmap_set_warnings(hexmap)
configure_file(cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/hexmap/version.h @ONLY)

# ---------------------------------------------------------------- pictures (VTK rendering)
add_library(hexmap_render src/hexmap/render/figures.cpp)
add_library(hexmap::render ALIAS hexmap_render)
target_link_libraries(hexmap_render PUBLIC hexmap::hexmap
  PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::RenderingCore VTK::RenderingOpenGL2
          VTK::RenderingAnnotation VTK::RenderingFreeType VTK::InteractionStyle VTK::IOImage
          VTK::FiltersGeometry VTK::FiltersCore)
vtk_module_autoinit(TARGETS hexmap_render MODULES VTK::RenderingOpenGL2 VTK::RenderingFreeType
  VTK::InteractionStyle)
hexmap_set_warnings(hexmap_render)

# ---------------------------------------------------------------- workflow: one subject from files to files, cohorts
add_library(hexmap_workflow
  src/hexmap/workflow/report.cpp
  src/hexmap/workflow/run_subject.cpp
  src/hexmap/workflow/manifest.cpp
  src/hexmap/workflow/batch.cpp
  src/hexmap/workflow/population.cpp
  src/hexmap/workflow/process.cpp
  src/hexmap/workflow/calculix.cpp
  src/hexmap/workflow/study.cpp
  src/hexmap/workflow/template_choice.cpp)
add_library(hexmap::workflow ALIAS hexmap_workflow)
target_link_libraries(hexmap_workflow PUBLIC hexmap::hexmap nlohmann_json::nlohmann_json)
hexmap_set_warnings(hexmap_workflow)

# ---------------------------------------------------------------- command-line tool
add_executable(hexmap_cli
  apps/hexmap/main.cpp
  apps/hexmap/cli.cpp
  apps/hexmap/cmd_map.cpp
  apps/hexmap/cmd_mesh.cpp
  apps/hexmap/cmd_blocks.cpp
  apps/hexmap/cmd_run.cpp
  apps/hexmap/cmd_correspondence.cpp
  apps/hexmap/cmd_batch.cpp
  apps/hexmap/cmd_population.cpp
  apps/hexmap/cmd_study.cpp
  apps/hexmap/cmd_material.cpp)
set_target_properties(hexmap_cli PROPERTIES OUTPUT_NAME hexmap)
target_link_libraries(hexmap_cli PRIVATE hexmap::workflow hexmap::render CLI11::CLI11)
hexmap_set_warnings(hexmap_cli)
# `cmake --install build --prefix /usr/local` puts the tool at /usr/local/bin/hexmap (the library
# is static and linked into it).
include(GNUInstallDirs)
install(TARGETS hexmap_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(HEXMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HEXMAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(HEXMAP_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
