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

# The files whose tests start threads, as a suite of their own for the ThreadSanitizer stage of
# `make test` (`make sanitize-ci`), which builds only these: the whole suite takes several times
# longer to build with the sanitizer than these few tests take to run. Found by their use of the
# thread library, so that a new threaded test is not left out.
set(HEXGUIDE_THREAD_TEST_SOURCES "")
foreach(source ${HEXGUIDE_TEST_SOURCES})
  file(STRINGS ${source} starts_threads REGEX "std::(thread|jthread|async)")
  if(starts_threads)
    list(APPEND HEXGUIDE_THREAD_TEST_SOURCES ${source})
  endif()
endforeach()
if(HEXGUIDE_THREAD_TEST_SOURCES)
  add_executable(hexguide_thread_tests EXCLUDE_FROM_ALL ${HEXGUIDE_THREAD_TEST_SOURCES})
  target_link_libraries(hexguide_thread_tests PRIVATE hexguide::core GTest::gtest
                                                      GTest::gtest_main)
  target_compile_options(hexguide_thread_tests PRIVATE -Wall -Wextra)
endif()
