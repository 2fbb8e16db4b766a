cmake_minimum_required(VERSION 3.16)
project(hexguide LANGUAGES CXX)

# Built by scikit-build-core (pip install .); HEXGUIDE_INPLACE puts the module next to the
# Python sources for a development loop with PYTHONPATH=python.
option(HEXGUIDE_INPLACE "Write hexguide/_core into python/hexguide" OFF)
# Where the module goes instead of python/hexguide, for builds that must not replace the
# development module (`make sanitize` writes its instrumented one into a copy of the package).
set(HEXGUIDE_MODULE_DIR "" CACHE PATH "Write hexguide/_core here (a package directory)")

add_subdirectory(cpp)

set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)

file(GLOB HEXGUIDE_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cpp)
pybind11_add_module(_core ${HEXGUIDE_BINDING_SOURCES})
target_link_libraries(_core PRIVATE hexguide::core)
target_compile_options(_core PRIVATE -Wall -Wextra)

if(HEXGUIDE_MODULE_DIR)
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${HEXGUIDE_MODULE_DIR})
elseif(HEXGUIDE_INPLACE)
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY
                                         ${CMAKE_CURRENT_SOURCE_DIR}/python/hexguide)
else()
  install(TARGETS _core LIBRARY DESTINATION hexguide)
endif()

# The built-in scenario files travel with the package (hexguide/scenarios/); in place they are
# read from the repository's scenarios/.
if(NOT HEXGUIDE_INPLACE)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/ DESTINATION hexguide/scenarios
          FILES_MATCHING PATTERN "*.yaml")
endif()
