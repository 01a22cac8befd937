# prsh — top-level build. Each folder under src/ and tests/ owns its own
# CMakeLists.txt; this file only sets the language standards, the warning
# policy, the sanitizer switch and finds the Debian-packaged dependencies.
cmake_minimum_required(VERSION 3.18)
project(prsh VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(PRSH_WERROR "Treat warnings as errors (CI)" OFF)
option(PRSH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

add_compile_options(-Wall -Wextra)
if(PRSH_WERROR)
  add_compile_options(-Werror)
endif()
if(PRSH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
# POSIX interfaces (clock_gettime, sigaction, ...) with strict C11.
add_compile_definitions(_POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LUA REQUIRED IMPORTED_TARGET lua5.4)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_library(READLINE_LIB readline REQUIRED)
find_path(READLINE_INCLUDE readline/readline.h REQUIRED)
find_library(MATH_LIB m)

# Where the Lua standard library of prsh lives, in the build tree and installed.
set(PRSH_LUA_SRC_DIR "${CMAKE_SOURCE_DIR}/lua")
include(GNUInstallDirs)
set(PRSH_LUA_INSTALL_DIR "${CMAKE_INSTALL_FULL_DATADIR}/prsh/lua")

enable_testing()
add_subdirectory(src/core)
add_subdirectory(src/sim)
add_subdirectory(src/calib)
add_subdirectory(src/plant)
add_subdirectory(src/opt)
add_subdirectory(src/ident)
add_subdirectory(src/can)
add_subdirectory(src/drivesim)
add_subdirectory(src/rig)
add_subdirectory(src/lua)
add_subdirectory(src/shell)
add_subdirectory(bench)
add_subdirectory(tests)
