cmake_minimum_required(VERSION 3.25)
project(cascade VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Rebuilds reuse unchanged objects when ccache is installed (optional).
find_program(CASCADE_CCACHE ccache)
if(CASCADE_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CASCADE_CCACHE})
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O3 -g -DNDEBUG")

option(CASCADE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CASCADE_BUILD_BENCH "Build the benchmarks under bench/" ON)
# AddressSanitizer and UndefinedBehaviorSanitizer on every target (make test-sanitize): -O1 with
# frame pointers for readable reports; any finding aborts the test that hit it.
option(CASCADE_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(CASCADE_SANITIZE)
  set(CASCADE_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
      -fno-omit-frame-pointer -g)
  add_compile_options(${CASCADE_SANITIZE_FLAGS})
  add_link_options(-fsanitize=address,undefined)
  set(CMAKE_CXX_FLAGS_RELEASE "-O1 -DNDEBUG")
endif()
# libFuzzer targets under ASan and UBSan (make fuzz): clang only; every library is instrumented
# for coverage, the fuzz/ targets link the fuzzer's main.
option(CASCADE_FUZZ "Build the libFuzzer targets of fuzz/ (clang)" OFF)
if(CASCADE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CASCADE_FUZZ needs clang++ (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  set(CMAKE_CXX_FLAGS_RELEASE "-O1 -DNDEBUG")
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d rgbd surface_matching ximgproc)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(Ceres REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-sign-compare)

# cascade_add_library(NAME SOURCES ... DEPS ...): one library per module under src/.
function(cascade_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(cascade_${name} STATIC ${ARG_SOURCES})
  target_include_directories(cascade_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(cascade_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(cascade_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

set(CASCADE_MODULES core io render synth templates scene prefilter hashing templatedb pyramid verify pso final chamfer edgelets pipeline eval app options)
add_subdirectory(src)
add_subdirectory(tools)

if(CASCADE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # cascade_add_test(NAME SOURCES ... DEPS ...): a GoogleTest binary registered with CTest.
  function(cascade_add_test name)
    cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
    add_executable(${name} ${ARG_SOURCES})
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
    target_compile_definitions(${name} PRIVATE
      CASCADE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
      CASCADE_TEST_OUTPUT_DIR="${PROJECT_BINARY_DIR}/test_output")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2")
  endfunction()
  add_subdirectory(tests)
endif()
if(CASCADE_BUILD_TESTS OR CASCADE_FUZZ)
  add_subdirectory(fuzz)
endif()

if(CASCADE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
