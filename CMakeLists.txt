cmake_minimum_required(VERSION 3.25)
project(recap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RECAP_WERROR "Treat warnings as errors" OFF)
option(RECAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RECAP_WITH_MPI "Build the MPI cluster mode of recap montecarlo" ON)
option(RECAP_BUILD_TESTS "Build the test suite" ON)
option(RECAP_BUILD_BENCH "Build the Google Benchmarks" ON)
option(RECAP_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(RECAP_WITH_PYTHON "Build the Python module recap (python/; needs pybind11 and numpy)" ON)

add_compile_options(-Wall -Wextra)
if(RECAP_WERROR)
  add_compile_options(-Werror)
endif()
# Eigen leaves EIGEN_STRONG_INLINE as plain `inline` on GCC and trusts its heuristics; in the
# large Jet functions (the estimator's residual, the capture ODE's exact Jacobian) GCC gives up
# and calls every small fixed-size loop (a Jet copy, a Jet sum) out of line. Eigen lets the
# macro be defined by the user; always_inline restores what MSVC's __forceinline does.
add_compile_definitions("EIGEN_STRONG_INLINE=inline __attribute__((always_inline))")
if(RECAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan, Eigen stops trusting malloc's 16-byte alignment and pads its allocations
  # (Eigen/src/Core/util/Memory.h); Debian's Ceres, built without ASan, does not. Eigen's
  # templates are instantiated on both sides, so a matrix one side allocates the other may
  # free: "bad-free" inside ceres::Covariance. Keep our Eigen on Ceres's convention (ASan's
  # malloc is 16-byte aligned on x86-64, which Ceres relies on anyway).
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
# Profile-guided optimisation (scripts/build-pgo runs both stages in one build folder):
# GENERATE instruments the code and writes its profile into RECAP_PGO_DIR when it runs, USE
# compiles with that profile. The profile changes only inlining and code layout, never the
# arithmetic, so a run gives the same numbers in every mode (docs/performance.md).
set(RECAP_PGO OFF CACHE STRING "Profile-guided optimisation: OFF, GENERATE or USE")
set_property(CACHE RECAP_PGO PROPERTY STRINGS OFF GENERATE USE)
set(RECAP_PGO_DIR "${CMAKE_BINARY_DIR}/pgo-profile" CACHE PATH
  "Where RECAP_PGO=GENERATE writes the profile and RECAP_PGO=USE reads it")
if(NOT RECAP_PGO MATCHES "^(OFF|GENERATE|USE)$")
  message(FATAL_ERROR "RECAP_PGO=${RECAP_PGO}: allowed values are OFF, GENERATE and USE")
endif()
if(NOT RECAP_PGO STREQUAL "OFF")
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    message(FATAL_ERROR
      "RECAP_PGO=${RECAP_PGO} needs GCC (the compiler is ${CMAKE_CXX_COMPILER_ID})")
  endif()
  if(RECAP_SANITIZE)
    message(FATAL_ERROR "RECAP_PGO=${RECAP_PGO} and RECAP_SANITIZE=ON: choose one")
  endif()
endif()
if(RECAP_PGO STREQUAL "GENERATE")
  # Plain counters: threads racing on them lose a few counts, which -fprofile-correction
  # mends; atomic ones made a two-thread study ten times slower. scripts/build-pgo trains on
  # one thread.
  add_compile_options(-fprofile-generate=${RECAP_PGO_DIR} -fprofile-update=single)
  add_link_options(-fprofile-generate=${RECAP_PGO_DIR})
elseif(RECAP_PGO STREQUAL "USE")
  file(GLOB_RECURSE recap_pgo_profiles "${RECAP_PGO_DIR}/*.gcda")
  if(NOT recap_pgo_profiles)
    message(FATAL_ERROR "RECAP_PGO=USE: no profile in RECAP_PGO_DIR=${RECAP_PGO_DIR} "
                        "(build with RECAP_PGO=GENERATE and run it first: scripts/build-pgo)")
  endif()
  # partial-training: code the training did not run keeps its ordinary optimisation;
  # missing-profile and coverage-mismatch: files the training never ran or that changed since
  # are compiled as without a profile, not refused.
  add_compile_options(-fprofile-use=${RECAP_PGO_DIR} -fprofile-partial-training
                      -fprofile-correction -Wno-missing-profile -Wno-coverage-mismatch)
endif()

if(RECAP_BUILD_FUZZ)
  # libFuzzer coverage in every library (fuzz/CMakeLists.txt; clang only, docs/reliability.md)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# --- dependencies (Debian 12 packages; see ../shared/DEPENDENCIES.md and scripts/install-deps)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED CONFIG)
# SUNDIALS: Debian's own source package built with optimisation (scripts/build-sundials, run
# by scripts/install-deps) when that build is complete, else Debian's libsundials, which is
# compiled at -O0 (the same numbers, a run about 10 % slower). `recap version --build` says
# which library a binary loads.
set(recap_sundials_default "${PROJECT_SOURCE_DIR}/.deps/sundials-6.4.1+dfsg1-3")
if(DEFINED ENV{RECAP_SUNDIALS_PREFIX})  # the script's own setting
  set(recap_sundials_default "$ENV{RECAP_SUNDIALS_PREFIX}")
endif()
set(RECAP_SUNDIALS_PREFIX "${recap_sundials_default}" CACHE PATH
  "Optimised SUNDIALS from scripts/build-sundials (used when complete)")
if(EXISTS "${RECAP_SUNDIALS_PREFIX}/.recap-build-complete")
  set(SUNDIALS_DIR "${RECAP_SUNDIALS_PREFIX}/lib/cmake/sundials" CACHE PATH
    "SUNDIALS' CMake package" FORCE)
  set(RECAP_SUNDIALS_LIBDIR "${RECAP_SUNDIALS_PREFIX}/lib")
elseif(SUNDIALS_DIR AND NOT EXISTS "${SUNDIALS_DIR}/SUNDIALSConfig.cmake")
  unset(SUNDIALS_DIR CACHE)  # a removed optimised build: back to Debian's
endif()
find_package(SUNDIALS 6.4 REQUIRED CONFIG
  COMPONENTS cvodes arkode nvecserial sunmatrixdense sunlinsoldense)
message(STATUS "recap: SUNDIALS ${SUNDIALS_VERSION} from ${SUNDIALS_DIR}")
find_package(Ceres 2.1 REQUIRED CONFIG)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt>=3.11)
find_package(NLopt 2.7 CONFIG QUIET
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx NO_DEFAULT_PATH)
if(NOT NLopt_FOUND)
  find_package(NLopt 2.7 REQUIRED CONFIG)
endif()
if(TARGET NLopt::nlopt_cxx)
  set(RECAP_NLOPT_TARGET NLopt::nlopt_cxx)
else()
  set(RECAP_NLOPT_TARGET NLopt::nlopt)
endif()
find_package(tomlplusplus 3.3 REQUIRED CONFIG)
find_package(CLI11 2.1 REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(fmt 9 REQUIRED CONFIG)
find_package(Threads REQUIRED)
if(RECAP_WITH_MPI)
  find_package(MPI 3.1 COMPONENTS CXX)
  if(NOT MPI_CXX_FOUND)
    message(STATUS "MPI not found: recap montecarlo runs without the cluster mode")
    set(RECAP_WITH_MPI OFF)
  endif()
endif()

# --- the Python module (python/, docs/python.md): Debian's interpreter, the one python3-numpy
# and python3-pybind11 are built for (a pyenv or virtualenv python3 first on PATH would
# otherwise be found first). Not in sanitizer or fuzzer builds: python3 cannot load an
# instrumented module without preloading the sanitizer runtime.
if(RECAP_WITH_PYTHON AND (RECAP_SANITIZE OR RECAP_BUILD_FUZZ))
  message(STATUS "Python module: off in sanitizer and fuzzer builds")
  set(RECAP_WITH_PYTHON OFF)
endif()
if(RECAP_WITH_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The python3 the module is built for")
  endif()
  find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.6 CONFIG QUIET)
    execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy"
                    RESULT_VARIABLE recap_numpy_missing OUTPUT_QUIET ERROR_QUIET)
  endif()
  if(NOT Python3_FOUND OR NOT pybind11_FOUND OR recap_numpy_missing)
    message(STATUS "Python module: off (needs python3-dev, pybind11-dev and python3-numpy for "
                   "${Python3_EXECUTABLE}; scripts/install-deps installs them)")
    set(RECAP_WITH_PYTHON OFF)
  else()
    message(STATUS "Python module: on, for ${Python3_EXECUTABLE} (${Python3_VERSION})")
    # The static libraries go into the module, a shared object.
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  endif()
endif()

# --- libraries, bottom layer first (no folder includes a higher one; docs/architecture.md)
foreach(layer common dynamics integrators optimization planner estimation studies tuning reports cli
              python)
  if(layer STREQUAL "python" AND NOT RECAP_WITH_PYTHON)
    continue()
  endif()
  if(EXISTS ${PROJECT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()

if(RECAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest 1.12 REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(RECAP_BUILD_BENCH)
  find_package(benchmark 1.7 REQUIRED CONFIG)
  add_subdirectory(bench)
endif()
if(RECAP_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
