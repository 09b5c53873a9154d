cmake_minimum_required(VERSION 3.22)
project(facet VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(FACET_TESTS "Build the test suite" ON)
option(FACET_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FACET_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(FACET_BENCH "Build the benchmarks (needs the peer libraries)" OFF)
option(FACET_REFERENCE "Build the reference-output generators (needs OpenSubdiv)" OFF)

add_compile_options(-Wall -Wextra)
if(FACET_FUZZ)
  # Coverage instrumentation and sanitizers on every library the fuzz targets exercise.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FACET_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(DRACO REQUIRED IMPORTED_TARGET draco)
find_package(TinyGLTF QUIET)
if(NOT TARGET TinyGLTF::tinygltf)
  pkg_check_modules(TINYGLTF REQUIRED IMPORTED_TARGET tinygltf)
endif()

# Every target includes by full path from the repository root: "core/mesh/mesh.h".
include_directories(${PROJECT_SOURCE_DIR})

# core: geometry algorithms; Eigen and the standard library only.
add_library(facet_core STATIC
  core/mesh/mesh.cpp
  core/mesh/mesh_ops.cpp
  core/mesh/halfedge_mesh.cpp
  core/analysis/measures.cpp
  core/analysis/topology.cpp
  core/analysis/curvature.cpp
  core/analysis/analyze.cpp
  core/analysis/distance.cpp
  core/remesh/decimate.cpp
  core/remesh/fit.cpp
  core/remesh/qem_avx2.cpp
  core/remesh/subdivide.cpp
  core/curves/curves.cpp
  core/implicit/scene.cpp
  core/implicit/marching_cubes.cpp
  core/levelset/level_set.cpp
  core/fluid/fluid.cpp
  core/fluid/multigrid.cpp
)
# Decimation's planning four edges at a time, called where the processor has AVX2 (no FMA: the
# same roundings as the scalar code). Elsewhere qem_avx2.cpp compiles to "not available".
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(core/remesh/qem_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mno-fma" COMPILE_DEFINITIONS FACET_QEM_AVX2)
endif()
find_package(OpenMP REQUIRED)
target_link_libraries(facet_core PUBLIC Eigen3::Eigen PRIVATE OpenMP::OpenMP_CXX)

# io: file formats, glTF and Draco at the edge of core.
add_library(facet_io STATIC
  core/io/mesh_io.cpp
  core/io/text_reader.cpp
  core/io/obj.cpp
  core/io/ply.cpp
  core/io/stl.cpp
  core/io/off.cpp
  core/io/gltf.cpp
  core/io/png.cpp
)
if(TARGET TinyGLTF::tinygltf)
  set(FACET_TINYGLTF TinyGLTF::tinygltf)
else()
  set(FACET_TINYGLTF PkgConfig::TINYGLTF)
endif()
# Order matters: Debian's libdraco.so exports its own, older copy of tinygltf. Linking
# libtinygltf first puts it first in DT_NEEDED, so tinygltf's symbols bind to the library
# whose struct layouts match <tiny_gltf.h> (the other order crashes in ~Model()).
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)  # stb_image_write for PNG (libstb-dev)
target_link_libraries(facet_io PUBLIC facet_core PRIVATE ${FACET_TINYGLTF} PkgConfig::DRACO nlohmann_json::nlohmann_json PkgConfig::STB)

# jobs: the job registry, parameter schemas and the job types.
add_library(facet_jobs STATIC
  server/jobs/registry.cpp
  server/jobs/schema.cpp
  server/jobs/mesh_stats.cpp
  server/jobs/analyze_job.cpp
  server/jobs/convert_job.cpp
  server/jobs/decimate_job.cpp
  server/jobs/subdivide_job.cpp
  server/jobs/curve_job.cpp
  server/jobs/scene_json.cpp
  server/jobs/implicit_job.cpp
  server/jobs/levelset_job.cpp
  server/jobs/fluid_job.cpp
)
target_link_libraries(facet_jobs PUBLIC facet_core facet_io nlohmann_json::nlohmann_json PRIVATE OpenMP::OpenMP_CXX)
target_compile_definitions(facet_jobs PUBLIC FACET_VERSION="${PROJECT_VERSION}")

# server: the stores (SQLite + blobs on one machine; PostgreSQL for replicas), the job queue
# and workers, the HTTP API.
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
add_library(facet_server STATIC
  server/jobs/store.cpp
  server/jobs/sqlite_store.cpp
  server/jobs/postgres_store.cpp
  server/jobs/job_manager.cpp
  server/http/problem.cpp
  server/http/server.cpp
)
target_link_libraries(facet_server PUBLIC facet_jobs PkgConfig::HTTPLIB PkgConfig::LIBPQ SQLite::SQLite3 OpenSSL::Crypto Threads::Threads)

# The executable: the CLI verbs and `facet serve`.
add_executable(facet
  server/main.cpp
  server/cli/cli.cpp
  server/cli/serve.cpp
  server/cli/progress_bar.cpp
)
target_link_libraries(facet PRIVATE facet_server)
set_target_properties(facet PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(FACET_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FACET_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(FACET_BENCH)
  add_subdirectory(bench)
endif()
if(FACET_REFERENCE)
  add_subdirectory(tests/reference)
endif()
