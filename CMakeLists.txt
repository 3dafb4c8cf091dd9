cmake_minimum_required(VERSION 3.22)
project(boxdem VERSION 0.1.0 LANGUAGES C CXX)

# Release with reproducible floating point by default: no -march=native, no -ffast-math, and FP
# contraction off so that a*b+c is never fused differently by different builds or call sites.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# -O3 rather than -O2: it inlines the bond laws' small Eigen kernels (a pad-bearing box test runs
# 1.23x faster, measured on the tiny soft-pad run) and gives the same numbers (no FP reassociation
# without -ffast-math; the tiny box test's summary is identical under both).
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")

option(BOXDEM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BOXDEM_NATIVE "Tune for this CPU (-march=native); results then differ from other builds" OFF)
option(BOXDEM_TESTS "Build the tests" ON)
option(BOXDEM_BENCH "Build the benchmarks" ON)

add_compile_options(-Wall -Wextra -ffp-contract=off)
if(BOXDEM_NATIVE)
  add_compile_options(-march=native)
endif()
if(BOXDEM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
set(HDF5_PREFER_PARALLEL OFF)
find_package(HDF5 1.10 REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(Threads REQUIRED)

add_subdirectory(schemas)
add_subdirectory(solver)
add_subdirectory(service)

if(BOXDEM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
