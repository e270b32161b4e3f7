cmake_minimum_required(VERSION 3.20)
# Debian's FCL/urdfdom/OMPL configs declare old minimum versions that CMake 4 rejects.
set(CMAKE_POLICY_VERSION_MINIMUM 3.5 CACHE STRING "" FORCE)
project(advplan VERSION 0.1.0 LANGUAGES CXX)

option(ADVPLAN_BUILD_TESTS "Build the GoogleTest suite (tests/cpp)" ON)
option(ADVPLAN_BUILD_PYTHON "Build the pybind11 extension advplan._core" ON)
# Portable by default: an x86-64-v2 baseline runs on any x86-64 machine of the last 15 years, and
# one binary executes the same instructions on every CPU, so a seed gives the same plans and the
# same numbers on an AMD and an Intel machine. -march=native (opt-in, local builds) lets the
# compiler use that CPU's vector units: faster, but results may differ in the last bits between
# machines, and a seeded run's tree with them.
option(ADVPLAN_NATIVE "Optimise for the building machine's CPU (-march=native; results then depend on the CPU)" OFF)
# `make test-sanitize`: the core, the extension and the C++ tests under ASan + UBSan.
option(ADVPLAN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# `make fuzz`: libFuzzer targets for the file readers (tests/fuzz); needs Clang, implies the sanitizers.
option(ADVPLAN_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (Clang)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

if(ADVPLAN_NATIVE)
  add_compile_options(-march=native)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-march=x86-64-v2 -mtune=generic)
endif()
# No fused multiply-adds the source did not ask for: contraction changes rounding with the
# instruction set, and so a seeded result with the build.
add_compile_options(-ffp-contract=off)
# sqrt and friends without errno (nothing here reads it): a square root becomes one instruction the
# compiler may vectorise, with the same correctly rounded result.
add_compile_options(-fno-math-errno)
if(ADVPLAN_SANITIZE OR ADVPLAN_BUILD_FUZZERS)
  # UBSan findings abort (no recover), so a clean run means none happened.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ADVPLAN_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "ADVPLAN_BUILD_FUZZERS needs Clang (libFuzzer): configure with CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fcl REQUIRED)
find_package(urdfdom REQUIRED)
find_package(assimp REQUIRED)
find_package(ompl REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TINYXML REQUIRED IMPORTED_TARGET tinyxml)

# ---- the engine: one library that the extension and the C++ tests both link ----
add_library(advplan_core STATIC
  cpp/src/model/geometry.cpp
  cpp/src/model/mesh_loader.cpp
  cpp/src/model/robot_model.cpp
  cpp/src/model/srdf.cpp
  cpp/src/model/urdf_loader.cpp
  cpp/src/collision/batch_cull.cpp
  cpp/src/collision/collision_world.cpp
  cpp/src/kinematics/inverse_kinematics.cpp
  cpp/src/motion/motion_encoder.cpp
  cpp/src/nn/conv_kernels.cpp
  cpp/src/nn/discriminator_network.cpp
  cpp/src/planning/cost.cpp
  cpp/src/planning/discriminator_cost.cpp
  cpp/src/planning/ompl_baseline.cpp
  cpp/src/planning/plan_many.cpp
  cpp/src/planning/rrt_star.cpp
  cpp/src/planning/scan_kernels.cpp
  cpp/src/simd/dispatch.cpp
)
# Kernels compiled once per x86-64 level and chosen at run time (cpp/src/simd/dispatch.hpp): one
# object library per variant, with that level's -march and the given definitions, into advplan_core.
function(advplan_kernel_variant name source variant)
  add_library(${name}_${variant} OBJECT ${source})
  target_include_directories(${name}_${variant} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  target_compile_definitions(${name}_${variant} PRIVATE ${ARGN})
  if(NOT variant STREQUAL "generic")
    target_compile_options(${name}_${variant} PRIVATE -march=x86-64-${variant} -mtune=generic)
  endif()
  target_sources(advplan_core PRIVATE $<TARGET_OBJECTS:${name}_${variant}>)
endfunction()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(ADVPLAN_CONV_VARIANTS v2 v3 v4)
  set(ADVPLAN_SCAN_VARIANTS v2 v3)  # AVX-512 measured no faster on the scan than AVX2
  set(ADVPLAN_CULL_VARIANTS v2 v3)  # eight floats per call: one AVX2 vector
else()
  set(ADVPLAN_CONV_VARIANTS generic)
  set(ADVPLAN_SCAN_VARIANTS generic)
  set(ADVPLAN_CULL_VARIANTS generic)
endif()
# The discriminator's convolutions (cpp/src/nn/conv_kernels.hpp), each variant with its floats per vector.
foreach(variant ${ADVPLAN_CONV_VARIANTS})
  set(width 4)
  if(variant STREQUAL "v3")
    set(width 8)
  elseif(variant STREQUAL "v4")
    set(width 16)
  endif()
  advplan_kernel_variant(advplan_conv cpp/src/nn/conv_kernel_variant.cpp ${variant}
                         ADVPLAN_CONV_VARIANT=${variant} ADVPLAN_CONV_WIDTH=${width})
endforeach()
# The neighbour scan's distance loop (cpp/src/planning/scan_kernels.hpp).
foreach(variant ${ADVPLAN_SCAN_VARIANTS})
  advplan_kernel_variant(advplan_scan cpp/src/planning/scan_kernel_variant.cpp ${variant} ADVPLAN_SCAN_VARIANT=${variant})
endforeach()
# The bounding-volume culls for several states at once (cpp/src/collision/batch_cull.hpp).
foreach(variant ${ADVPLAN_CULL_VARIANTS})
  advplan_kernel_variant(advplan_cull cpp/src/collision/batch_cull_variant.cpp ${variant} ADVPLAN_CULL_VARIANT=${variant})
  # Four doubles are wider than SSE's registers; they pass only between this file's own functions,
  # so the calling convention GCC warns of is nobody's. Fused multiply-adds where the level has
  # them: the culls keep a micron to spare, so their last bits are free to differ.
  target_compile_options(advplan_cull_${variant} PRIVATE -Wno-psabi -ffp-contract=fast)
endforeach()
target_include_directories(advplan_core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src ${urdfdom_INCLUDE_DIRS} ${OMPL_INCLUDE_DIRS})
target_link_libraries(advplan_core
  PUBLIC Eigen3::Eigen
  PRIVATE fcl ${urdfdom_LIBRARIES} ${OMPL_LIBRARIES} assimp::assimp PkgConfig::TINYXML nlohmann_json::nlohmann_json)
find_package(Threads REQUIRED)
target_link_libraries(advplan_core PUBLIC Threads::Threads)
target_compile_options(advplan_core PRIVATE -Wall -Wextra -Wpedantic)

if(ADVPLAN_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE
    bindings/module.cpp
    bindings/model.cpp
    bindings/collision.cpp
    bindings/kinematics.cpp
    bindings/motion.cpp
    bindings/nn.cpp
    bindings/planning.cpp)
  target_link_libraries(_core PRIVATE advplan_core)
  target_compile_definitions(_core PRIVATE ADVPLAN_VERSION="${PROJECT_VERSION}")
  install(TARGETS _core LIBRARY DESTINATION advplan)
  install(DIRECTORY data/robots DESTINATION advplan/data)

  # Type stubs come from the built module itself (pybind11-stubgen), never by hand.
  # The module is imported from a staging folder holding an empty `advplan` package (found before
  # the real one, which may be on sys.path), so the stubs carry the module's real name.
  # SKBUILD_EDITABLE_SKIP (naming this build tree) keeps an editable install of advplan from
  # answering that import with a rebuild of the tree that is being built.
  set(ADVPLAN_STUB_STAGE ${CMAKE_CURRENT_BINARY_DIR}/stub_stage)
  # A sanitized module cannot be imported without the sanitizer runtime preloaded: no stubs then.
  if(NOT ADVPLAN_SANITIZE)
  add_custom_command(TARGET _core POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E make_directory ${ADVPLAN_STUB_STAGE}/advplan
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_core> ${ADVPLAN_STUB_STAGE}/advplan/
    COMMAND ${CMAKE_COMMAND} -E touch ${ADVPLAN_STUB_STAGE}/advplan/__init__.py
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${ADVPLAN_STUB_STAGE} SKBUILD_EDITABLE_SKIP=${CMAKE_CURRENT_BINARY_DIR}
            ${Python_EXECUTABLE} -m pybind11_stubgen advplan._core --numpy-array-use-type-var
            -o ${CMAKE_CURRENT_BINARY_DIR}/stubs --exit-code
    COMMENT "Generating type stubs for advplan._core"
    VERBATIM)
  install(DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/stubs/advplan/_core DESTINATION advplan)
  endif()
endif()

if(ADVPLAN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(advplan_tests
    tests/cpp/test_robot_model.cpp
    tests/cpp/test_collision_world.cpp
    tests/cpp/test_motion_encoder.cpp
    tests/cpp/test_nn.cpp
    tests/cpp/test_kinematics.cpp
    tests/cpp/test_planning.cpp)
  target_link_libraries(advplan_tests PRIVATE advplan_core GTest::gtest_main)
  # White-box tests of internals (nearest neighbours) include cpp/src.
  target_include_directories(advplan_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src ${OMPL_INCLUDE_DIRS})
  target_link_libraries(advplan_tests PRIVATE ${OMPL_LIBRARIES})
  target_compile_definitions(advplan_tests PRIVATE
    ADVPLAN_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    ADVPLAN_SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")
  include(GoogleTest)
  gtest_discover_tests(advplan_tests DISCOVERY_TIMEOUT 60)
endif()

if(ADVPLAN_BUILD_FUZZERS)
  foreach(reader urdf srdf safetensors)
    add_executable(fuzz_${reader} tests/fuzz/fuzz_${reader}.cpp)
    target_link_libraries(fuzz_${reader} PRIVATE advplan_core)
    target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
    target_compile_definitions(fuzz_${reader} PRIVATE ADVPLAN_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  endforeach()
endif()
