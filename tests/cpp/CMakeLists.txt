# The system's GoogleTest on the host; built from Debian's googletest sources when cross-compiling
# (the host's libraries are for the wrong architecture).
if(CMAKE_CROSSCOMPILING AND EXISTS /usr/src/googletest/CMakeLists.txt)
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
  add_subdirectory(/usr/src/googletest ${CMAKE_CURRENT_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

file(GLOB HEXGUIDE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(hexguide_tests ${HEXGUIDE_TEST_SOURCES})
target_link_libraries(hexguide_tests PRIVATE hexguide::core GTest::gtest GTest::gtest_main)
target_compile_options(hexguide_tests PRIVATE -Wall -Wextra)
# Discovery runs the binary, through CMAKE_CROSSCOMPILING_EMULATOR (qemu) when cross-compiling.
gtest_discover_tests(hexguide_tests DISCOVERY_TIMEOUT 120)
