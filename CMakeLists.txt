# The compiled tick (cpp/): one nanobind module, `_wbmc_tick`, built by scikit-build-core from
# `pip install -e .`. Optional: with no C++ compiler, no Python headers, or WBMC_COMPILED=OFF
# (`pip install -e . -C cmake.define.WBMC_COMPILED=OFF`), nothing is built, the install still
# succeeds, and the Python tick runs (`wbmc info` says so).
#
# Pinocchio is used header-only (its templates compiled here; no link to libpinocchio): the
# model comes from Python as arrays, so no object crosses between this module and `pin`.
# Its algorithms are compiled for the five joint types a model can have (cpp/types.hpp's joint
# collection, not pinocchio's 25): the one translation unit then peaks at ~2.8 GB of compiler
# memory instead of ~4.4 GB, and builds in two thirds of the time.
cmake_minimum_required(VERSION 3.18)
project(wbmc_tick LANGUAGES NONE)

# Not a cached option: a build directory kept between installs must not remember an OFF.
if(NOT DEFINED WBMC_COMPILED)
  set(WBMC_COMPILED ON)
endif()
set(wbmc_build_compiled ${WBMC_COMPILED})
unset(WBMC_COMPILED CACHE)

function(wbmc_skip why)
  message(WARNING "wbmc: the compiled tick is not built (${why}); the Python tick will run.")
endfunction()

if(NOT wbmc_build_compiled)
  wbmc_skip("WBMC_COMPILED=OFF")
  return()
endif()

include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  wbmc_skip("no C++ compiler found; install one, e.g. `apt-get install g++`, and reinstall")
  return()
endif()
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 COMPONENTS Interpreter Development.Module)
if(NOT Python_Development.Module_FOUND)
  wbmc_skip("no Python development headers; install e.g. `apt-get install python3-dev`")
  return()
endif()

# Headers from the build environment's wheels (pyproject's build-system.requires):
# libpinocchio and cmeel-boost (pinocchio, boost), cmeel-eigen (Eigen).
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import cmeel, pathlib; print(pathlib.Path(cmeel.__file__).resolve().parents[1] / 'cmeel.prefix')"
  OUTPUT_VARIABLE WBMC_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE)
# (not find_path: its cache would keep the first isolated build environment's temporary path)
set(WBMC_PINOCCHIO_INCLUDE "${WBMC_CMEEL_PREFIX}/include")
set(WBMC_EIGEN_INCLUDE "${WBMC_CMEEL_PREFIX}/include/eigen3")
message(STATUS "wbmc: headers from ${WBMC_CMEEL_PREFIX}")
if(NOT EXISTS "${WBMC_PINOCCHIO_INCLUDE}/pinocchio/config.hpp"
   OR NOT EXISTS "${WBMC_EIGEN_INCLUDE}/Eigen/Core")
  wbmc_skip("pinocchio or Eigen headers not found under ${WBMC_CMEEL_PREFIX}")
  return()
endif()

execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
find_package(nanobind CONFIG REQUIRED)

# NOMINSIZE: nanobind optimises for size by default (-Os), ~30% slower here.
nanobind_add_module(_wbmc_tick NOMINSIZE NOSTRIP NB_STATIC cpp/module.cpp)
# Built for the CPU it is built on (AVX2/FMA for Eigen's products, where the CPU has them): no
# Eigen object crosses between this module and another library (the model comes as arrays,
# MuJoCo's data through its C API), so the alignment this sets is this module's own. A wheel
# to copy to other machines: `-C cmake.define.WBMC_NATIVE=OFF`.
if(NOT DEFINED WBMC_NATIVE)
  set(WBMC_NATIVE ON)
endif()
if(WBMC_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag("-march=native" WBMC_HAS_MARCH_NATIVE)
  if(WBMC_HAS_MARCH_NATIVE)
    target_compile_options(_wbmc_tick PRIVATE -march=native)
    message(STATUS "wbmc: built for this CPU (-march=native)")
  endif()
endif()
unset(WBMC_NATIVE CACHE)
target_include_directories(_wbmc_tick SYSTEM PRIVATE
  "${WBMC_PINOCCHIO_INCLUDE}" "${WBMC_EIGEN_INCLUDE}")
target_include_directories(_wbmc_tick PRIVATE cpp)
target_compile_definitions(_wbmc_tick PRIVATE
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_MPL_LIMIT_LIST_SIZE=30
  BOOST_MPL_LIMIT_VECTOR_SIZE=30 BOOST_FUSION_INVOKE_MAX_ARITY=12)

# The loop step (cpp/loop_step.hpp) calls MuJoCo's C API, resolved at run time from the library
# the `mujoco` package loaded: only its headers are needed here (the build environment's
# `mujoco` wheel). Without them the module is built without it and the Python step runs.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import importlib.util, pathlib; s = importlib.util.find_spec('mujoco'); print(pathlib.Path(list(s.submodule_search_locations)[0]) / 'include')"
  OUTPUT_VARIABLE WBMC_MUJOCO_INCLUDE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(WBMC_MUJOCO_INCLUDE AND EXISTS "${WBMC_MUJOCO_INCLUDE}/mujoco/mujoco.h")
  message(STATUS "wbmc: MuJoCo headers from ${WBMC_MUJOCO_INCLUDE}")
  target_include_directories(_wbmc_tick SYSTEM PRIVATE "${WBMC_MUJOCO_INCLUDE}")
  target_compile_definitions(_wbmc_tick PRIVATE WBMC_LOOP_STEP)
  target_link_libraries(_wbmc_tick PRIVATE ${CMAKE_DL_LIBS})
else()
  message(WARNING "wbmc: no MuJoCo headers (the mujoco package's include/); the loop step is "
                  "not built, the Python step will run.")
endif()
install(TARGETS _wbmc_tick LIBRARY DESTINATION .)
