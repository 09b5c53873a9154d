# Benchmarks against peer libraries (installed by scripts/bench, not by CI):
# tinyobjloader, meshoptimizer, OpenSubdiv, OpenMesh, CGAL; the draco_encoder CLI and wrk
# are driven by scripts/bench.
find_path(TINYOBJ_INCLUDE tiny_obj_loader.h)
find_library(TINYOBJ_LIB tinyobjloader)
if(NOT TINYOBJ_INCLUDE OR NOT TINYOBJ_LIB)
  message(FATAL_ERROR "bench needs libtinyobjloader-dev (scripts/bench installs it)")
endif()
find_package(meshoptimizer REQUIRED)
add_executable(facet_bench facet_bench.cpp)
target_include_directories(facet_bench PRIVATE ${TINYOBJ_INCLUDE} ${PROJECT_SOURCE_DIR})
target_link_libraries(facet_bench PRIVATE facet_jobs ${TINYOBJ_LIB})
target_compile_definitions(facet_bench PRIVATE FACET_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data" FACET_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}")

# Subdivision against OpenSubdiv, OpenMesh and CGAL. Debian's OpenSubdivConfig.cmake names
# static archives the package does not ship, so the shared library is found directly.
find_library(OSD_CPU osdCPU REQUIRED)
find_library(OPENMESH_CORE OpenMeshCore REQUIRED)
find_library(OPENMESH_TOOLS OpenMeshTools REQUIRED)
find_package(CGAL REQUIRED)
add_executable(subdivide_bench subdivide_bench.cpp)
target_include_directories(subdivide_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(subdivide_bench PRIVATE FACET_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data" FACET_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}")
target_compile_definitions(subdivide_bench PRIVATE _USE_MATH_DEFINES)
target_link_libraries(subdivide_bench PRIVATE facet_io ${OSD_CPU} ${OPENMESH_TOOLS} ${OPENMESH_CORE} CGAL::CGAL)

# Marching cubes against OpenVDB here (VTK and scikit-image from bench/implicit_peers.py).
find_library(OPENVDB_LIB openvdb REQUIRED)
find_library(TBB_LIB tbb REQUIRED)
find_library(IMATH_LIB Imath-3_1 REQUIRED)
find_package(OpenMP REQUIRED)
add_executable(implicit_bench implicit_bench.cpp)
target_include_directories(implicit_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(implicit_bench PRIVATE facet_core nlohmann_json::nlohmann_json ${OPENVDB_LIB} ${TBB_LIB} ${IMATH_LIB} OpenMP::OpenMP_CXX)

# Decimation against meshoptimizer, OpenMesh's Decimater and CGAL's edge_collapse.
add_executable(decimate_bench decimate_bench.cpp)
target_include_directories(decimate_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(decimate_bench PRIVATE _USE_MATH_DEFINES)
target_link_libraries(decimate_bench PRIVATE facet_io meshoptimizer::meshoptimizer ${OPENMESH_TOOLS} ${OPENMESH_CORE} CGAL::CGAL)
# GCC 12 warns inside CGAL's Garland-Heckbert policies (an Eigen 4x4 in its headers): not ours.
target_compile_options(decimate_bench PRIVATE -Wno-maybe-uninitialized)

# The fluid solver on its own (no packaged peer).
add_executable(fluid_bench fluid_bench.cpp)
target_include_directories(fluid_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(fluid_bench PRIVATE facet_core)

# Level sets against OpenVDB (one thread each).
add_executable(levelset_bench levelset_bench.cpp)
target_include_directories(levelset_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(levelset_bench PRIVATE facet_io ${OPENVDB_LIB} ${TBB_LIB} ${IMATH_LIB} OpenMP::OpenMP_CXX)
