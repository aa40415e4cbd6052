cmake_minimum_required(VERSION 3.25)
project(flashcov VERSION 0.1.0 LANGUAGES CXX)

# Release by default: coverage on city meshes is a hot loop.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
include(GNUInstallDirs)

option(FLASHCOV_WERROR "Treat warnings in flashcov's own code as errors" OFF)
option(FLASHCOV_BUILD_TESTS "Build the unit tests" ON)
option(FLASHCOV_FUZZ "Build the libFuzzer targets (clang only)" OFF)
option(FLASHCOV_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FLASHCOV_LIBRARY "Build the shared libflashcov, its C++ API and the Python module" ON)

# Warnings for our own targets only (dependencies' headers are SYSTEM).
add_library(flashcov_warnings INTERFACE)
target_compile_options(flashcov_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor $<$<BOOL:${FLASHCOV_WERROR}>:-Werror>)
# No errno from libm: flashcov never reads it, and exp's underflow path is slow with it.
add_compile_options(-fno-math-errno)
# No fused multiply-add contraction (g++ contracts by default in C++ where -march gives FMA):
# with it a build with -march=native computes the bits of the plain x86-64 build, and the
# scalar and SIMD segment builders stay equal (engine/coverage/evaluator.h, MakeVisibilitySegments).
add_compile_options(-ffp-contract=off)
# g++ 12 reports a false -Wrestrict inside std::string for `"literal" + std::string&&`
# (GCC bug 105329); it is not about our code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(flashcov_warnings INTERFACE -Wno-restrict)
endif()

# libflashcov links the engine's static rooms into a shared object: position-independent code,
# without the symbol interposition -fPIC would otherwise assume (it keeps g++ inlining as before).
if(FLASHCOV_LIBRARY)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-fno-semantic-interposition)
  endif()
endif()

if(FLASHCOV_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FLASHCOV_FUZZ needs clang (CXX=clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

if(FLASHCOV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)
find_package(citygml REQUIRED)  # CityGML input; xerces-c is its XML parser (errors by line)
find_package(XercesC REQUIRED)
find_package(GDAL REQUIRED)  # scene.crs and the georeferenced outputs (engine/geo)
# mpirun across ranks (apps/README.md, "mpirun"): built whenever CMake finds MPI, but for the
# sanitizer build, which never touches it (OpenMPI's own allocations would read as leaks).
if(NOT FLASHCOV_SANITIZE)
  enable_language(C)  # FindMPI's C component compiles a C test
  find_package(MPI COMPONENTS C)
endif()

add_subdirectory(sensors)
add_subdirectory(occlusion)
add_subdirectory(engine)
add_subdirectory(apps)

if(FLASHCOV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FLASHCOV_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
