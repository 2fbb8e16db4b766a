find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB HEXGUIDE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(hexguide_tests ${HEXGUIDE_TEST_SOURCES})
target_link_libraries(hexguide_tests PRIVATE hexguide::core GTest::gtest GTest::gtest_main)
target_compile_options(hexguide_tests PRIVATE -Wall -Wextra)
gtest_discover_tests(hexguide_tests DISCOVERY_TIMEOUT 60)
