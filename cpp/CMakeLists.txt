cmake_minimum_required(VERSION 3.16)
# 3.16 is what JetPack 5 (Ubuntu 20.04) ships; stay within it.
project(hexguide_core LANGUAGES CXX)

option(HEXGUIDE_BUILD_TESTS "Build the GoogleTest suite in tests/cpp" OFF)
option(HEXGUIDE_WITH_PCL "Build the pcl::PointCloud adapter" ON)
option(HEXGUIDE_WERROR "Treat compiler warnings as errors" OFF)
# "address" (AddressSanitizer + UndefinedBehaviorSanitizer, LeakSanitizer included) or "thread"
# (ThreadSanitizer); empty for none. `make sanitize` builds and runs both suites with them.
set(HEXGUIDE_SANITIZE "" CACHE STRING "Sanitizers: address, thread or empty")
if(HEXGUIDE_SANITIZE STREQUAL "address")
  set(HEXGUIDE_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                              -fno-omit-frame-pointer)
elseif(HEXGUIDE_SANITIZE STREQUAL "thread")
  set(HEXGUIDE_SANITIZE_FLAGS -fsanitize=thread -fno-omit-frame-pointer)
elseif(NOT HEXGUIDE_SANITIZE STREQUAL "")
  message(FATAL_ERROR "HEXGUIDE_SANITIZE must be address, thread or empty, got ${HEXGUIDE_SANITIZE}")
endif()
# Carried by hexguide::core to everything that links it (the tests, the extension).
add_library(hexguide_sanitize INTERFACE)
if(HEXGUIDE_SANITIZE_FLAGS)
  target_compile_options(hexguide_sanitize INTERFACE ${HEXGUIDE_SANITIZE_FLAGS})
  target_link_options(hexguide_sanitize INTERFACE ${HEXGUIDE_SANITIZE_FLAGS})
endif()
if(HEXGUIDE_SANITIZE STREQUAL "address")
  # Under __SANITIZE_ADDRESS__ Eigen stops trusting glibc's 16-byte malloc alignment and frees
  # its buffers as hand-aligned blocks (the pointer stored 8 bytes before). The prebuilt PCL
  # libraries are not sanitized: they allocate a cloud's points with plain malloc, and a cloud
  # they filled, freed here, would be freed at the wrong address. The sanitizer's malloc keeps
  # the 16-byte alignment (PclAdapter.EigenBuffersArePlainMallocBlocks checks it), so both sides
  # keep PCL's rule.
  target_compile_definitions(hexguide_sanitize INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

file(GLOB HEXGUIDE_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB HEXGUIDE_PCL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/pcl/*.cpp)

add_library(hexguide_core STATIC ${HEXGUIDE_CORE_SOURCES})
add_library(hexguide::core ALIAS hexguide_core)
target_include_directories(hexguide_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(hexguide_core PUBLIC Eigen3::Eigen hexguide_sanitize)
target_compile_options(hexguide_core PRIVATE -Wall -Wextra -Wpedantic)
if(HEXGUIDE_WERROR)
  target_compile_options(hexguide_core PRIVATE -Werror)
endif()
# The per-return loops of the local map vectorise only without errno and trapping semantics
# (they never read errno and never trap).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/range_image.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/local_map.cpp
  PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

if(HEXGUIDE_WITH_PCL)
  # Debian's PCL config drags in VTK (which fails without MPI) unless we ask only for
  # the components we use.
  set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
  find_package(PCL 1.10 REQUIRED COMPONENTS common filters)
  target_sources(hexguide_core PRIVATE ${HEXGUIDE_PCL_SOURCES})
  target_include_directories(hexguide_core SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
  target_link_libraries(hexguide_core PUBLIC ${PCL_LIBRARIES})
  target_compile_definitions(hexguide_core PUBLIC HEXGUIDE_WITH_PCL=1)
endif()

if(HEXGUIDE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../tests/cpp ${CMAKE_CURRENT_BINARY_DIR}/tests)
endif()

include(GNUInstallDirs)
install(TARGETS hexguide_core ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/hexguide DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
